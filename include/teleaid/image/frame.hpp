// A captured frame as it travels capture → vision → display: a borrowed view of the pixels
// (a driver buffer or a pool slot, never copied) plus its identity and timestamps.
//
// Ownership: the Source that produced a frame owns its pixels. Whoever holds a CapturedFrame
// may read `luma` until the frame is handed back with Source::release(); the pipeline returns
// every frame to the capture thread, which alone calls release().
#pragma once

#include <cstdint>

#include "teleaid/image/image.hpp"
#include "teleaid/image/yuv.hpp"

namespace teleaid {

// CLOCK_MONOTONIC nanoseconds (the clock V4L2 stamps buffers with).
std::int64_t monotonic_ns();

// When each stage touched the frame, CLOCK_MONOTONIC ns; 0 = not reached.
struct FrameTimestamps {
    std::int64_t capture_ns = 0;  // the driver's timestamp (exposure end) or the source's
    std::int64_t dequeue_ns = 0;  // handed to the pipeline by the capture thread
    std::int64_t vision_start_ns = 0;
    std::int64_t vision_end_ns = 0;
    std::int64_t compose_start_ns = 0;
    std::int64_t compose_end_ns = 0;
    std::int64_t shown_ns = 0;  // on screen (after pan / vsync where the display has them)
};

struct CapturedFrame {
    ImageView luma;  // 8-bit luma; valid until released
    // The same picture in colour where the source has it (V4L2 YUYV, NV12, YU12; a colour Y4M
    // with FileSourceOptions::colour; the synthetic scene camera); empty otherwise. Borrowed
    // like `luma`. Only the scene camera's path reads it (the wrist view stays luma).
    YCbCrView colour;
    std::uint64_t sequence = 0;        // the source's frame counter (the driver's, for V4L2)
    int buffer_index = -1;             // the source's own handle for release()
    std::uint32_t dropped_before = 0;  // frames the source lost just before this one (sequence gaps)
    // Its exposure time where the source knows it (a camera set to manual exposure, the
    // synthetic camera); < 0: unknown (auto exposure, files). The tracker expects the motion
    // streak from it, or estimates the exposure where it is unknown.
    double exposure_ms = -1.0;
    FrameTimestamps times;
};

}  // namespace teleaid
