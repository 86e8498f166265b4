// A V4L2 camera through libv4l2: mmap streaming over a small pool of driver buffers handed
// along without copying. GREY and NV12 luma is a view straight into the driver buffer (stride
// = bytesperline); YUYV luma is extracted into a preallocated plane per buffer; anything else
// is converted by libv4l2 to YU12, whose first plane is the luma. Each frame's `colour` views
// the same buffer in colour (YUYV, NV12, YU12; grey for GREY), for the scene camera. Each frame keeps the
// driver's timestamp (CLOCK_MONOTONIC) and sequence number; gaps in the sequence are counted
// in dropped_before.
//
// This header names no kernel types; the implementation lives in the device library.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "teleaid/capture/source.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/image/yuv.hpp"

namespace teleaid {

struct V4l2SourceOptions {
    std::string device = "/dev/video0";
    int width = 640;  // refused unless the camera delivers exactly this size
    int height = 480;
    int fps = 60;     // requested with VIDIOC_S_PARM (0: leave as is); a refusal is a warning
    int buffers = 4;  // driver buffers requested (the driver may give more or fewer, >= 2)
    // "auto", "GREY", "YUYV", "NV12" (native only) or "YU12" (libv4l2 converts if needed).
    std::string pixel_format = "auto";
    bool prefer_colour = false;  // "auto" tries NV12 and YUYV before GREY (the scene camera)
    // false: open, ioctl and mmap straight to the kernel, no libv4l2 (so no conversion: YU12
    // only where the camera offers it). For libcamera's V4L2 layer (libcamerify), which sees
    // only the program's own calls.
    bool use_libv4l2 = true;
    // >= 0: manual exposure of this time, ms (V4L2_CID_EXPOSURE_AUTO = manual, then
    // V4L2_CID_EXPOSURE_ABSOLUTE in its 100 µs units), read back; a camera without the
    // controls is a warning. < 0: the camera's own exposure, left alone.
    double exposure_ms = -1.0;
    double gain = -1.0;  // >= 0: V4L2_CID_GAIN, in the driver's units; < 0: left alone
};

// Threading: every method from one thread (the capture thread). The pixels of a held frame may
// be read from any thread until it is released; stop() invalidates frames still held, so
// release every frame first.
class V4l2Source final : public Source {
public:
    // The exposure read back after setting it (manual), also in each CapturedFrame; < 0 on auto
    // exposure or without the control.
    double exposure_ms() const { return exposure_read_ms_; }
    explicit V4l2Source(V4l2SourceOptions options);
    ~V4l2Source() override;

    // Opens, checks and configures the device, maps its buffers and starts streaming. Errors
    // name the device: missing, no permission, busy, not a V4L2 capture device, no streaming,
    // unsupported pixel format, another size than asked for.
    Result<void> start() override;
    // Streams off, unmaps and closes; safe after the device vanished and when not started.
    void stop() override;
    // Polls up to `timeout_ms`. kFrame, kTimeout, kStarved (every buffer held); a vanished
    // camera (ENODEV, EIO, a poll error) is an Error "camera DEV vanished: ...": stop(), then
    // start() again later (ReopeningSource does that).
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override;
    // Queues the buffer back to the driver.
    void release(const CapturedFrame& frame) override;

    int buffer_count() const override { return static_cast<int>(buffers_.size()); }
    int width() const override { return options_.width; }
    int height() const override { return options_.height; }
    bool live() const override { return true; }
    std::string describe() const override;

    // Whether the device is driven through libv4l2 (use_libv4l2), once started.
    bool through_libv4l2() const { return !direct_; }
    // The pixel format in use (a fourcc, e.g. "GREY"), and whether libv4l2 converts to it.
    const std::string& pixel_format() const { return format_name_; }
    bool converted() const { return converted_; }
    // Frames the driver skipped (sequence gaps) or marked bad, since start().
    std::uint64_t dropped_total() const { return dropped_total_; }

private:
    struct Buffer {
        void* start = nullptr;
        std::size_t length = 0;
        bool held = false;
        Image luma;  // YUYV only: the extracted luma plane
    };

    YCbCrView colour_view(const std::uint8_t* pixels, std::size_t length) const;
    Result<void> open_and_configure();
    // The steps of open_and_configure(), in order.
    Result<void> open_device();
    Result<std::uint32_t> choose_format();
    Result<void> set_format(std::uint32_t fourcc);
    void request_frame_rate();
    void apply_controls();  // exposure and gain; a refusal is a warning
    Result<void> map_buffers();
    Result<void> start_streaming();
    void close_device();
    Error device_error(const std::string& what, int err) const;

    V4l2SourceOptions options_;
    int fd_ = -1;
    bool direct_ = false;  // the kernel's calls, not libv4l2's (options_.use_libv4l2 false)
    bool streaming_ = false;
    std::vector<Buffer> buffers_;
    int held_count_ = 0;
    std::uint32_t fourcc_ = 0;
    std::string format_name_;
    bool converted_ = false;
    int bytes_per_line_ = 0;
    std::string card_;  // the driver's name for the camera
    bool have_sequence_ = false;
    std::uint32_t last_sequence_ = 0;
    std::uint32_t pending_drops_ = 0;  // bad buffers since the last frame
    std::uint64_t dropped_total_ = 0;
    bool warned_timestamp_ = false;
    bool warned_short_ = false;
    double exposure_read_ms_ = -1.0;
};

}  // namespace teleaid
