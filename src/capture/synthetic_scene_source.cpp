#include "teleaid/capture/synthetic_scene_source.hpp"

#include <algorithm>

#include <spdlog/spdlog.h>

#include "teleaid/image/yuv.hpp"

namespace teleaid {

SyntheticSceneSource::SyntheticSceneSource(const CameraModel& wrist_camera, const TargetModel& target,
                                           SyntheticSceneSourceOptions options)
    : options_(options),
      trajectory_(options.trajectory, wrist_camera, target),
      renderer_(target, options.view, Trajectory::home_pose()) {}

SyntheticSceneSource::~SyntheticSceneSource() { stop(); }

Result<void> SyntheticSceneSource::start() {
    if (pool_.held_count() > 0) return frames_still_held("synthetic scene camera", pool_);
    const int w = options_.view.width, h = options_.view.height;
    pool_.configure(options_.buffers, w, h, 2 * Yuv420Image::chroma_size(w, h));
    clock_.start(options_.paced ? period_ns_of(options_.fps) : 0);
    next_index_ = 0;
    started_ = true;
    return {};
}

void SyntheticSceneSource::stop() {
    if (started_ && pool_.held_count() > 0)
        spdlog::warn("synthetic scene camera: stopped with {} frames still held", pool_.held_count());
    started_ = false;
}

Result<GrabStatus> SyntheticSceneSource::grab(CapturedFrame& out, int timeout_ms) {
    if (!started_) return make_error("synthetic scene camera: grab() before start()");
    if (options_.frames > 0 && next_index_ >= options_.frames) return GrabStatus::kEnd;
    const int slot = pool_.acquire();
    if (slot < 0) return GrabStatus::kStarved;
    std::int64_t k = next_index_;
    std::uint32_t dropped = 0;
    std::int64_t capture_ns = 0;
    const bool paced = clock_.period_ns() > 0;
    if (paced) {
        if (!clock_.wait_newest(timeout_ms, k, dropped)) {
            pool_.unacquire(slot);
            return GrabStatus::kTimeout;
        }
        capture_ns = clock_.due_ns(k);
    }
    // The tool where the wrist camera is at this frame's time.
    const double t_s =
        paced ? static_cast<double>(capture_ns - clock_.start_ns()) * 1e-9 : static_cast<double>(k) / options_.fps;
    const Transform T_wrist = trajectory_.pose_at(t_s * options_.trajectory_fps, options_.trajectory_fps);
    Image& luma = pool_.image(slot);
    std::uint8_t* cb = pool_.chroma(slot);
    const int w = options_.view.width, h = options_.view.height;
    std::uint8_t* cr = cb + Yuv420Image::chroma_size(w, h);
    renderer_.render(T_wrist, luma.data(), cb, cr);
    const std::int64_t now = monotonic_ns();
    next_index_ = k + 1;
    out.luma = luma.view();
    out.colour = YCbCrView::i420(luma.data(), cb, cr, w, h, w, (w + 1) / 2);
    out.sequence = static_cast<std::uint64_t>(k);
    out.buffer_index = slot;
    out.dropped_before = dropped;
    out.exposure_ms = -1.0;
    out.times = FrameTimestamps{};
    out.times.capture_ns = paced ? capture_ns : now;
    out.times.dequeue_ns = now;
    return GrabStatus::kFrame;
}

void SyntheticSceneSource::release(const CapturedFrame& frame) {
    if (!pool_.release(frame.buffer_index))
        spdlog::error("synthetic scene camera: release() of a frame that is not held (buffer {})", frame.buffer_index);
}

std::string SyntheticSceneSource::describe() const {
    return std::string("synthetic scene camera, ") + trajectory_name(options_.trajectory) + ", " +
           std::to_string(options_.view.width) + "x" + std::to_string(options_.view.height) + " colour" +
           (options_.paced ? " at " + std::to_string(static_cast<int>(options_.fps + 0.5)) + " fps"
                           : std::string(" unpaced"));
}

}  // namespace teleaid
