#include "teleaid/capture/synthetic_source.hpp"

#include <algorithm>
#include <cstdint>

#include <spdlog/spdlog.h>

namespace teleaid {
namespace {

FrameTruth frame_truth(const RenderTruth& t) {
    FrameTruth f;
    f.T_camera_target = t.T_camera_target;
    f.rings_visible = static_cast<int>(std::count(t.visible.begin(), t.visible.end(), true));
    return f;
}

}  // namespace

SyntheticSource::SyntheticSource(const CameraModel& camera, const TargetModel& target, SyntheticSourceOptions options)
    : options_(options), renderer_(camera, target), trajectory_(options.trajectory, camera, target, options.scene) {
    options_.buffers = std::max(options_.buffers, 1);
    slots_.resize(static_cast<std::size_t>(options_.buffers));
}

RenderTruth SyntheticSource::render_frame(std::int64_t k, MutableImageView out) {
    const int n = trajectory_.exposure_parts(k, options_.fps, parts_);
    return renderer_.render_exposure(trajectory_.scene(k, options_.fps),
                                     std::span<const SceneParams>(parts_.data(), static_cast<std::size_t>(n)), out);
}

Result<void> SyntheticSource::prerender(int count) {
    if (count < 1) return make_error("synthetic camera: prerender needs at least one frame");
    if (started_) return make_error("synthetic camera: prerender() after start()");
    prerendered_.clear();
    prerendered_truth_.clear();
    prerendered_.reserve(static_cast<std::size_t>(count));
    prerendered_truth_.reserve(static_cast<std::size_t>(count));
    for (int k = 0; k < count; ++k) {
        prerendered_.emplace_back(width(), height());
        const RenderTruth t = render_frame(k, prerendered_.back().mutable_view());
        prerendered_truth_.push_back(frame_truth(t));
    }
    return {};
}

Result<void> SyntheticSource::start() {
    if (!(options_.fps > 0.0) && options_.paced) return make_error("synthetic camera: paced needs fps > 0");
    if (pool_.held_count() > 0) return frames_still_held("synthetic camera", pool_);
    // Pixels of their own only when rendering per grab.
    if (prerendered_.empty())
        pool_.configure(options_.buffers, width(), height());
    else
        pool_.configure(options_.buffers, 0, 0);
    pacer_.start(period_ns_of(options_.fps));
    clock_.start(period_ns_of(options_.fps));
    next_index_ = 0;
    dropped_total_ = 0;
    started_ = true;
    return {};
}

void SyntheticSource::stop() {
    if (started_ && pool_.held_count() > 0)
        spdlog::warn("synthetic camera: stopped with {} frames still held", pool_.held_count());
    started_ = false;
}

Result<GrabStatus> SyntheticSource::grab(CapturedFrame& out, int timeout_ms) {
    if (!started_) return make_error("synthetic camera: grab() before start()");
    if (options_.frames > 0 && next_index_ >= options_.frames) return GrabStatus::kEnd;
    const int slot = pool_.acquire();
    if (slot < 0) return GrabStatus::kStarved;

    std::int64_t k = next_index_;
    std::int64_t capture_ns = 0;
    std::uint32_t dropped = 0;
    const bool paced = options_.paced && clock_.period_ns() > 0;
    if (paced && options_.live) {
        if (!clock_.wait_newest(timeout_ms, k, dropped)) {
            pool_.unacquire(slot);
            return GrabStatus::kTimeout;
        }
        if (options_.frames > 0 && k >= options_.frames) {
            next_index_ = options_.frames;
            pool_.unacquire(slot);
            return GrabStatus::kEnd;
        }
        capture_ns = clock_.due_ns(k);
    } else if (paced) {
        if (!pacer_.wait(timeout_ms, capture_ns)) {
            pool_.unacquire(slot);
            return GrabStatus::kTimeout;
        }
    }

    Slot& s = slots_[static_cast<std::size_t>(slot)];
    if (prerendered_.empty()) {
        Image& image = pool_.image(slot);
        s.truth = frame_truth(render_frame(k, image.mutable_view()));
        out.luma = image.view();
    } else {
        const auto i = static_cast<std::size_t>(k % static_cast<std::int64_t>(prerendered_.size()));
        s.truth = prerendered_truth_[i];
        out.luma = prerendered_[i].view();
    }
    s.sequence = static_cast<std::uint64_t>(k);
    const std::int64_t now = monotonic_ns();
    if (paced && !options_.live) pacer_.advance();
    if (!paced) capture_ns = now;

    next_index_ = k + 1;
    dropped_total_ += dropped;
    out.sequence = static_cast<std::uint64_t>(k);
    out.exposure_ms = exposure_ms();
    out.buffer_index = slot;
    out.dropped_before = dropped;
    out.times = FrameTimestamps{};
    out.times.capture_ns = capture_ns;
    out.times.dequeue_ns = now;
    return GrabStatus::kFrame;
}

void SyntheticSource::release(const CapturedFrame& frame) {
    if (!pool_.release(frame.buffer_index))
        spdlog::error("synthetic camera: release() of a frame that is not held (buffer {})", frame.buffer_index);
}

std::optional<FrameTruth> SyntheticSource::truth(const CapturedFrame& frame) const {
    if (frame.buffer_index < 0 || frame.buffer_index >= static_cast<int>(slots_.size())) return std::nullopt;
    const Slot& s = slots_[static_cast<std::size_t>(frame.buffer_index)];
    if (s.sequence != frame.sequence) return std::nullopt;
    return s.truth;
}

std::string SyntheticSource::describe() const {
    std::string s = std::string("synthetic camera, ") + trajectory_name(options_.trajectory) + ", " +
                    std::to_string(width()) + "x" + std::to_string(height());
    if (options_.paced)
        s += " at " + std::to_string(static_cast<int>(options_.fps + 0.5)) + " fps";
    else
        s += " unpaced";
    s += options_.live ? ", live" : ", replay (no drops)";
    if (!prerendered_.empty()) s += ", " + std::to_string(prerendered_.size()) + " frames prerendered";
    return s;
}

}  // namespace teleaid
