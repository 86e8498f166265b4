#include "sinks.hpp"

#include <cinttypes>
#include <cmath>
#include <cstring>
#include <ctime>
#include <numbers>

#include "teleaid/telemetry/json_writer.hpp"

namespace teleaid::app {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;  // as the display converts

std::array<double, 16> row_major(const Transform& T) {
    const Eigen::Matrix4d m = T.matrix();
    std::array<double, 16> out{};
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out[static_cast<std::size_t>(4 * r + c)] = m(r, c);
    return out;
}

// A 4×4 matrix as four rows of numbers, full precision.
void print_matrix(std::FILE* f, const std::array<double, 16>& m) {
    char buf[16 * (telemetry::kMaxNumberChars + 2) + 32];
    telemetry::JsonWriter w(buf);
    w.begin_array();
    for (std::size_t r = 0; r < 4; ++r) {
        w.begin_array();
        for (std::size_t c = 0; c < 4; ++c) w.number(m[4 * r + c]);
        w.end_array();
    }
    w.end_array();
    std::fwrite(w.text().data(), 1, w.size(), f);
}

std::int64_t realtime_ns() {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

telemetry::FrameReport frame_report(std::uint64_t index, const CapturedFrame& frame, const AidFrame& aid) {
    const TrackResult& t = aid.track;
    telemetry::FrameReport r;
    r.frame = index;
    r.sequence = frame.sequence;
    r.capture_ns = frame.times.capture_ns;
    r.state = to_string(t.state);
    r.found = t.found;
    r.degraded = t.found && t.degraded;
    if (t.found) r.T_camera_target = row_major(t.T_camera_target);
    r.has_goal = aid.has_goal;
    if (aid.has_goal)
        r.goal = std::string_view(aid.goal_name.data(), strnlen(aid.goal_name.data(), aid.goal_name.size()));
    r.has_error = aid.has_error;
    if (aid.has_error) {
        const PoseError& e = aid.error;
        r.error = {e.translation_mm.x(),         e.translation_mm.y(),       e.translation_mm.z(),
                   e.rotation.pitch * kRadToDeg, e.rotation.yaw * kRadToDeg, e.rotation.roll * kRadToDeg};
        r.within_tolerance = aid.within_tolerance;
    }
    return r;
}

Result<std::unique_ptr<SceneFile>> SceneFile::open(const std::string& path) {
    auto reader = Y4mReader::open(path);
    if (!reader) return reader.error();
    if (!(*reader)->is_420_or_mono())
        return make_error(path + ": colour space '" + (*reader)->header().colorspace +
                          "': the scene camera's recording must be 4:2:0 or mono");
    std::unique_ptr<SceneFile> s(new SceneFile());
    s->image_ = Yuv420Image((*reader)->header().width, (*reader)->header().height);
    s->reader_ = std::move(reader).value();
    return s;
}

YCbCrView SceneFile::frame(std::uint64_t index) {
    while (!ended_ && next_ <= index) {
        const Result<bool> got = reader_->read_frame(image_.luma(), image_.chroma());
        if (!got || !*got) {
            ended_ = true;
            if (!got)
                std::fprintf(stderr, "teleaid: scene: %s (the last scene frame stays)\n", got.message().c_str());
            else
                std::fprintf(stderr, "teleaid: scene: ended after %llu frames (the last one stays)\n",
                             static_cast<unsigned long long>(next_));
            break;
        }
        have_ = true;
        ++next_;
    }
    return have_ ? image_.view() : YCbCrView{};
}

Result<void> DisplaySink::consume(CapturedFrame& frame, const AidFrame& aid) {
    if (scene_) compositor_.set_scene(scene_->frame(frame.sequence));
    if (scene_camera_) {
        const SceneShown shown = scene_camera_->newest(monotonic_ns());
        compositor_.set_scene(shown.picture, shown.sign);
    }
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
    if (scene_camera_) {
        const SceneShown shown = scene_camera_->newest(monotonic_ns());
        compositor_.set_scene(shown.picture, shown.sign);
    }
    (void)compositor_.compose(ImageView{}, aid, fb_);
}

Result<void> DisplaySink::finish() {
    if (recorder_) return recorder_->close();
    return {};
}

Result<void> LogSink::consume(CapturedFrame& frame, const AidFrame& aid) {
    const TrackResult& r = aid.track;
    const telemetry::FrameReport report = frame_report(index_++, frame, aid);
    std::FILE* f = out_;
    std::fprintf(f, "{\"frame\": %" PRIu64 ", \"sequence\": %" PRIu64 ", \"state\": \"%s\", \"found\": %s",
                 report.frame, report.sequence, to_string(r.state), r.found ? "true" : "false");
    if (r.found) {
        std::fputs(", \"points_px\": [", f);
        for (int i = 0; i < kTargetPoints; ++i)
            std::fprintf(f, "%s[%.6f, %.6f]", i ? ", " : "", r.points_px[i].x(), r.points_px[i].y());
        std::fputs("], \"T_camera_target\": ", f);
        print_matrix(f, report.T_camera_target);
        std::fprintf(f, ", \"reprojection_rms_px\": %.5f, \"degraded\": %s, \"points_valid\": %u",
                     r.reprojection_rms_px, report.degraded ? "true" : "false", static_cast<unsigned>(r.points_valid));
    } else {
        std::fprintf(f, ", \"reason\": \"%s\"", r.reason);
    }
    const double latency_us = frame.times.vision_end_ns > 0
                                  ? static_cast<double>(frame.times.vision_end_ns - frame.times.capture_ns) * 1e-3
                                  : 0.0;
    std::fprintf(f, ", \"process_us\": %.1f, \"latency_us\": %.1f", r.process_us, latency_us);
    std::fprintf(f,
                 ", \"stage_us\": {\"threshold\": %.1f, \"components\": %.1f, \"ccc\": %.1f, \"target\": %.1f, "
                 "\"pose\": %.1f}",
                 r.times.threshold_us, r.times.components_us, r.times.ccc_us, r.times.target_us, r.times.pose_us);
    if (report.has_error) {
        char buf[512];
        telemetry::JsonWriter w(buf);
        w.begin_object();
        telemetry::write_error_members(w, report.error);
        w.key("within_tolerance").boolean(report.within_tolerance);
        w.end_object();
        std::fputs(", \"error\": ", f);
        std::fwrite(w.text().data(), 1, w.size(), f);
    }
    if (const auto truth = source_.truth(frame)) {
        std::fputs(", \"truth_T_camera_target\": ", f);
        print_matrix(f, row_major(truth->T_camera_target));
        std::fprintf(f, ", \"truth_rings_visible\": %d", truth->rings_visible);
    }
    std::fputs("}\n", f);
    if (std::ferror(f)) return make_error("log: write error");
    return {};
}

Result<void> TelemetrySink::consume(CapturedFrame& frame, const AidFrame& aid) {
    const telemetry::FrameReport report = frame_report(index_++, frame, aid);
    telemetry::SendStamp stamp;
    stamp.seq = seq_++;
    stamp.sent_realtime_ns = realtime_ns();
    stamp.sent_ns = monotonic_ns();
    const std::size_t n = telemetry::encode_datagram(report, stamp, buffer_);
    // Every report fits (tests/test_telemetry.cpp checks the largest); a gap in seq would show it.
    if (n > 0) (void)sender_.send(std::span<const char>(buffer_, n));
    if (latencies_ns_.size() < latencies_ns_.capacity()) latencies_ns_.push_back(stamp.sent_ns - report.capture_ns);
    return {};
}

std::string TelemetrySink::summary() const {
    std::string s = std::to_string(seq_) + " datagrams";
    for (const telemetry::DestinationStats& d : sender_.stats())
        s += ", " + d.address + " (" + d.resolved + "): " + std::to_string(d.sent) + " sent, " +
             std::to_string(d.dropped) + " dropped (socket buffer full), " + std::to_string(d.errors) + " errors";
    return s;
}

}  // namespace teleaid::app
