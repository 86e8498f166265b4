// The pipeline's sinks the CLI wires up: the operator's screen, the per-frame log, PNG
// snapshots and a recording of the composed screen. All run on the display thread.
#pragma once

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "teleaid/capture/source.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/display/framebuffer.hpp"
#include "teleaid/display/screen_recorder.hpp"
#include "teleaid/pipeline/frame_sink.hpp"

namespace teleaid::app {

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
    std::string snapshot_dir_;
    int snapshot_every_ = 0;
    std::string snapshot_path_ = "teleaid-snapshot.png";
    std::atomic<bool> snapshot_requested_{false};
    std::uint64_t frames_ = 0;
};

// One JSON object per frame (docs/DESIGN.md "teleaid replay"): frame, state, found, points_px,
// T_camera_target, reprojection_rms_px, degraded, process_us, latency_us, stage_us, and the
// synthetic camera's truth where the source knows it.
class LogSink : public FrameSink {
public:
    LogSink(std::FILE* out, const Source& source) : out_(out), source_(source) {}
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override;

private:
    std::FILE* out_;
    const Source& source_;
    std::uint64_t index_ = 0;
};

}  // namespace teleaid::app
