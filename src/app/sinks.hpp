// The pipeline's sinks the CLI wires up: the operator's screen, the per-frame log, PNG
// snapshots, a recording of the composed screen and the telemetry datagrams. All run on the
// display thread.
#pragma once

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "teleaid/capture/source.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/display/framebuffer.hpp"
#include "teleaid/display/screen_recorder.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/image/yuv.hpp"
#include "teleaid/pipeline/frame_sink.hpp"
#include "teleaid/pipeline/scene_capture.hpp"
#include "teleaid/telemetry/datagram.hpp"
#include "teleaid/telemetry/udp_sender.hpp"

namespace teleaid::app {

// `replay --scene`: a scene recording (Y4M, 4:2:0 or mono) played frame for frame beside the wrist
// one: frame(k) is the scene file's frame k, read forward; past its end, or after a damaged frame,
// the last good one stays (said once on stderr).
class SceneFile {
public:
    static Result<std::unique_ptr<SceneFile>> open(const std::string& path);
    YCbCrView frame(std::uint64_t index);

private:
    std::unique_ptr<Y4mReader> reader_;
    Yuv420Image image_;
    std::uint64_t next_ = 0;  // index of the next frame in the file
    bool have_ = false;
    bool ended_ = false;
};

// Composes each frame into the framebuffer; optionally records the screen (Y4M) and writes a
// PNG every `snapshot_every` frames into `snapshot_dir`.
class DisplaySink : public FrameSink {
public:
    DisplaySink(Compositor& compositor, Framebuffer& framebuffer) : compositor_(compositor), fb_(framebuffer) {}
    void record_to(std::unique_ptr<ScreenRecorder> recorder) { recorder_ = std::move(recorder); }
    void snapshots(std::string dir, int every) {
        snapshot_dir_ = std::move(dir);
        snapshot_every_ = every;
    }
    // Where the snapshot command writes (set before the pipeline starts).
    void snapshot_path(std::string path) { snapshot_path_ = std::move(path); }
    // Layout paper: the scene picture shown beside each wrist frame (set before the pipeline starts).
    void scene_from(std::unique_ptr<SceneFile> scene) { scene_ = std::move(scene); }
    // Layout paper: the live scene camera's newest picture (or its sign) beside each wrist frame
    // (borrowed; set before the pipeline starts).
    void scene_camera(SceneCapture* camera) { scene_camera_ = camera; }
    // After the pipeline stopped, before the scene camera stops: the compositor forgets its picture.
    void detach_scene() { compositor_.set_scene(YCbCrView{}); }
    // Any thread: the next frame's screen is also written to the snapshot path.
    void request_snapshot() { snapshot_requested_.store(true, std::memory_order_release); }
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override;
    void idle(const AidFrame& aid) override;
    Result<void> finish();
    std::uint64_t frames() const { return frames_; }

private:
    Compositor& compositor_;
    Framebuffer& fb_;
    std::unique_ptr<ScreenRecorder> recorder_;
    std::unique_ptr<SceneFile> scene_;
    SceneCapture* scene_camera_ = nullptr;
    std::string snapshot_dir_;
    int snapshot_every_ = 0;
    std::string snapshot_path_ = "teleaid-snapshot.png";
    std::atomic<bool> snapshot_requested_{false};
    std::uint64_t frames_ = 0;
};

// One processed frame as both the per-frame log and the telemetry datagram carry it: the pose
// row-major, the error as the display shows it (mm, degrees). `index` is the frame's "frame".
// The report borrows the goal's name from `aid`.
telemetry::FrameReport frame_report(std::uint64_t index, const CapturedFrame& frame, const AidFrame& aid);

// One JSON object per frame (docs/DESIGN.md "teleaid replay"): frame, state, found, points_px,
// T_camera_target, reprojection_rms_px, degraded, process_us, latency_us, stage_us, and the
// synthetic camera's truth where the source knows it. The pose, the error and the truth are
// written in full precision (telemetry::JsonWriter), the same digits as the telemetry datagram.
class LogSink : public FrameSink {
public:
    LogSink(std::FILE* out, const Source& source) : out_(out), source_(source) {}
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override;

private:
    std::FILE* out_;
    const Source& source_;
    std::uint64_t index_ = 0;
};

// One telemetry datagram per frame (telemetry/datagram.hpp) to every destination of `sender`,
// without blocking. First in the sink list, so a datagram leaves before the frame is composed.
// A datagram per processed frame. The live session hands it to the pipeline as its
// VisionObserver, so it is sent on the vision thread right after the vision step: every processed
// frame, not only those the display shows, and never behind the display thread.
class TelemetrySink : public FrameSink, public VisionObserver {
public:
    explicit TelemetrySink(telemetry::UdpSender& sender) : sender_(sender) {}
    // Never fails: drops and unreachable destinations are counted by the sender.
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override;
    void processed(const CapturedFrame& frame, const AidFrame& aid) noexcept override {
        CapturedFrame copy = frame;
        (void)consume(copy, aid);
    }

    // Before the pipeline starts (bench): keep sent_ns - capture_ns of the first `capacity`
    // datagrams, preallocated.
    void record_latencies(std::size_t capacity) { latencies_ns_.reserve(capacity); }
    const std::vector<std::int64_t>& latencies_ns() const { return latencies_ns_; }  // after the run
    std::uint64_t datagrams() const { return seq_; }                                 // after the run
    const telemetry::UdpSender& sender() const { return sender_; }
    // "N datagrams: addr (resolved) S sent, D dropped (socket buffer full), E errors; ...", for
    // the commands' closing lines.
    std::string summary() const;

private:
    telemetry::UdpSender& sender_;
    std::uint64_t index_ = 0;
    std::uint64_t seq_ = 0;
    std::vector<std::int64_t> latencies_ns_;
    char buffer_[telemetry::kMaxDatagramBytes];
};

}  // namespace teleaid::app
