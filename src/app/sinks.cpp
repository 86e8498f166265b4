#include "sinks.hpp"

#include <cinttypes>
#include <cmath>
#include <numbers>

namespace teleaid::app {
namespace {

void print_matrix(std::FILE* f, const Transform& T) {
    const Eigen::Matrix4d m = T.matrix();
    std::fputc('[', f);
    for (int r = 0; r < 4; ++r) {
        std::fprintf(f, "%s[%.9g, %.9g, %.9g, %.9g]", r ? ", " : "", m(r, 0), m(r, 1), m(r, 2), m(r, 3));
    }
    std::fputc(']', f);
}

}  // namespace

Result<void> DisplaySink::consume(CapturedFrame& frame, const AidFrame& aid) {
    const Result<ComposeTimes> t = compositor_.compose(frame.luma, aid, fb_);
    if (!t.ok()) return t.error();
    frame.times.compose_start_ns = t->start_ns;
    frame.times.compose_end_ns = t->end_ns;
    frame.times.shown_ns = t->shown_ns;
    ++frames_;
    if (recorder_) {
        if (Result<void> r = recorder_->write(fb_.shown_buffer()); !r.ok()) return r;
    }
    if (snapshot_every_ > 0 && (frames_ - 1) % static_cast<std::uint64_t>(snapshot_every_) == 0) {
        char name[64];
        std::snprintf(name, sizeof name, "/screen_%06" PRIu64 ".png", frame.sequence);
        if (Result<void> r = write_screen_png(snapshot_dir_ + name, fb_.shown_buffer()); !r.ok()) return r;
    }
    if (snapshot_requested_.exchange(false, std::memory_order_acq_rel)) {
        if (Result<void> r = write_screen_png(snapshot_path_, fb_.shown_buffer()); !r.ok()) return r;
    }
    return {};
}

void DisplaySink::idle(const AidFrame& aid) {
    // No new picture: the aid is redrawn over a grey field so the operator sees the camera is gone.
    (void)compositor_.compose(ImageView{}, aid, fb_);
}

Result<void> DisplaySink::finish() {
    if (recorder_) return recorder_->close();
    return {};
}

Result<void> LogSink::consume(CapturedFrame& frame, const AidFrame& aid) {
    const TrackResult& r = aid.track;
    std::FILE* f = out_;
    std::fprintf(f, "{\"frame\": %" PRIu64 ", \"sequence\": %" PRIu64 ", \"state\": \"%s\", \"found\": %s", index_++,
                 frame.sequence, to_string(r.state), r.found ? "true" : "false");
    if (r.found) {
        std::fputs(", \"points_px\": [", f);
        for (int i = 0; i < kTargetPoints; ++i)
            std::fprintf(f, "%s[%.6f, %.6f]", i ? ", " : "", r.points_px[i].x(), r.points_px[i].y());
        std::fputs("], \"T_camera_target\": ", f);
        print_matrix(f, r.T_camera_target);
        std::fprintf(f, ", \"reprojection_rms_px\": %.5f, \"degraded\": %s, \"points_valid\": %u",
                     r.reprojection_rms_px, r.degraded ? "true" : "false", static_cast<unsigned>(r.points_valid));
    } else {
        std::fprintf(f, ", \"reason\": \"%s\"", r.reason);
    }
    const double latency_us =
        frame.times.vision_end_ns > 0 ? static_cast<double>(frame.times.vision_end_ns - frame.times.capture_ns) * 1e-3 : 0.0;
    std::fprintf(f, ", \"process_us\": %.1f, \"latency_us\": %.1f", r.process_us, latency_us);
    std::fprintf(f,
                 ", \"stage_us\": {\"threshold\": %.1f, \"components\": %.1f, \"ccc\": %.1f, \"target\": %.1f, "
                 "\"pose\": %.1f}",
                 r.times.threshold_us, r.times.components_us, r.times.ccc_us, r.times.target_us, r.times.pose_us);
    if (aid.has_error) {
        const auto& e = aid.error;
        std::fprintf(f,
                     ", \"error\": {\"x_mm\": %.4f, \"y_mm\": %.4f, \"z_mm\": %.4f, \"pitch_deg\": %.4f, "
                     "\"yaw_deg\": %.4f, \"roll_deg\": %.4f, \"within_tolerance\": %s}",
                     e.translation_mm.x(), e.translation_mm.y(), e.translation_mm.z(),
                     e.rotation.pitch * 180.0 / std::numbers::pi, e.rotation.yaw * 180.0 / std::numbers::pi,
                     e.rotation.roll * 180.0 / std::numbers::pi,
                     aid.within_tolerance ? "true" : "false");
    }
    if (const auto truth = source_.truth(frame)) {
        std::fputs(", \"truth_T_camera_target\": ", f);
        print_matrix(f, truth->T_camera_target);
        std::fprintf(f, ", \"truth_rings_visible\": %d", truth->rings_visible);
    }
    std::fputs("}\n", f);
    if (std::ferror(f)) return make_error("log: write error");
    return {};
}

}  // namespace teleaid::app
