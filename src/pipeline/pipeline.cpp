#include "teleaid/pipeline/pipeline.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstring>

#include <spdlog/spdlog.h>

namespace teleaid {
namespace {

constexpr int kGrabTimeoutMs = 5;                   // how often capture gives returned buffers back when no frame comes
constexpr std::int64_t kIdleAfterNs = 250'000'000;  // no frame this long: the sinks are told (camera stalled)
constexpr std::size_t kCommandSlots = 64;
constexpr std::size_t kHousekeepingSlots = 16;

}  // namespace

Pipeline::Pipeline(Source& source, VisionStage& vision, std::span<FrameSink* const> sinks, const PipelineParams& params,
                   Mode mode, VisionObserver* observer)
    : source_(source),
      vision_(vision),
      sinks_(sinks.begin(), sinks.end()),
      observer_(observer),
      params_(params),
      mode_(mode),
      to_vision_(static_cast<std::size_t>(params.ring_capacity)),
      to_display_(static_cast<std::size_t>(params.ring_capacity)),
      // Return rings hold every buffer the source has, so a return never fails.
      vision_returns_(static_cast<std::size_t>(source.buffer_count() + 2 * params.ring_capacity)),
      display_returns_(static_cast<std::size_t>(source.buffer_count() + 2 * params.ring_capacity)),
      commands_(kCommandSlots),
      housekeeping_(kHousekeepingSlots),
      goals_(kHousekeepingSlots) {}

Pipeline::~Pipeline() { stop(); }

Result<void> Pipeline::start() {
    if (running_) return {};
    stop_ = false;
    finished_ = false;
    running_ = true;
    capture_ = std::thread([this] { capture_loop(); });
    vision_thread_ = std::thread([this] { vision_loop(); });
    display_ = std::thread([this] { display_loop(); });
    return {};
}

void Pipeline::stop() {
    if (!running_) return;
    stop_.store(true, std::memory_order_release);
    vision_bell_.ring();
    display_bell_.ring();
    capture_bell_.ring();
    display_.join();
    vision_thread_.join();
    capture_.join();
    // Whatever is still in flight goes back to the source.
    CapturedFrame f;
    while (to_vision_.try_pop(f)) source_.release(f);
    while (Shown* s = to_display_.front()) {
        source_.release(s->frame);
        to_display_.pop();
    }
    give_back_returns();
    running_ = false;
    finished_ = true;
    finished_bell_.ring();
}

bool Pipeline::source_failed() const {
    return (finished_.load(std::memory_order_acquire) || !running_) && !source_error_.empty();
}

std::string Pipeline::source_error() const { return source_failed() ? source_error_ : std::string(); }

void Pipeline::wait_finished() {
    for (;;) {
        const std::uint32_t seen = finished_bell_.value.load(std::memory_order_acquire);
        if (finished_.load(std::memory_order_acquire) || !running_) return;
        finished_bell_.value.wait(seen, std::memory_order_acquire);
    }
}

bool Pipeline::post_command(const CommandEvent& event) {
    if (!commands_.try_push(event)) return false;
    vision_bell_.ring();
    return true;
}

bool Pipeline::poll_housekeeping(HousekeepingRequest& out) { return housekeeping_.try_pop(out); }

bool Pipeline::post_goal(const std::optional<Goal>& goal) {
    if (!goals_.try_push(goal)) return false;
    vision_bell_.ring();
    return true;
}

PipelineStats Pipeline::stats() const {
    PipelineStats s;
    s.captured = captured_.load(std::memory_order_relaxed);
    s.processed = processed_.load(std::memory_order_relaxed);
    s.shown = shown_.load(std::memory_order_relaxed);
    s.dropped_source = dropped_source_.load(std::memory_order_relaxed);
    s.dropped_vision = dropped_vision_.load(std::memory_order_relaxed);
    s.dropped_display = dropped_display_.load(std::memory_order_relaxed);
    s.source_errors = source_errors_.load(std::memory_order_relaxed);
    s.sink_errors = sink_errors_.load(std::memory_order_relaxed);
    s.last_shown_ns = last_shown_ns_.load(std::memory_order_relaxed);
    s.last_captured_ns = last_captured_ns_.load(std::memory_order_relaxed);
    s.capture_alive_ns = capture_alive_ns_.load(std::memory_order_relaxed);
    s.state = static_cast<TrackerState>(last_state_.load(std::memory_order_relaxed));
    const std::uint8_t f = last_found_.load(std::memory_order_relaxed);
    s.found = f & 1;
    s.degraded = f & 2;
    s.finished = finished_.load(std::memory_order_acquire);
    s.source_failed = s.finished && source_failed();
    return s;
}

void Pipeline::configure_thread(int cpu, const char* name) {
    pthread_setname_np(pthread_self(), name);
    if (cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(cpu, &set);
        if (const int err = pthread_setaffinity_np(pthread_self(), sizeof set, &set))
            spdlog::warn("pipeline: cannot pin thread {} to CPU {}: {}", name, cpu, std::strerror(err));
    }
    if (params_.realtime_priority > 0) {
        sched_param sp{};
        sp.sched_priority = params_.realtime_priority;
        if (const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp))
            spdlog::warn("pipeline: cannot set SCHED_FIFO priority {} for thread {}: {}", params_.realtime_priority,
                         name, std::strerror(err));
    }
}

void Pipeline::give_back_returns() {
    CapturedFrame f;
    while (vision_returns_.try_pop(f)) {
        source_.release(f);
        held_.fetch_sub(1, std::memory_order_relaxed);
    }
    while (display_returns_.try_pop(f)) {
        source_.release(f);
        held_.fetch_sub(1, std::memory_order_relaxed);
    }
}

void Pipeline::end_of_stream() {
    source_ended_.store(true, std::memory_order_release);
    vision_bell_.ring();
    // Keep giving buffers back until the others are done.
    while (!stop_.load(std::memory_order_acquire) && !finished_.load(std::memory_order_acquire)) {
        const std::uint32_t b = capture_bell_.value.load(std::memory_order_acquire);
        give_back_returns();
        if (stop_.load(std::memory_order_acquire) || finished_.load(std::memory_order_acquire)) break;
        capture_bell_.value.wait(b, std::memory_order_acquire);
    }
    give_back_returns();
}

void Pipeline::capture_loop() {
    configure_thread(params_.capture_cpu, "teleaid-capture");
    std::int64_t last_frame_ns = monotonic_ns();
    std::int64_t idle_rung_ns = 0;
    while (!stop_.load(std::memory_order_acquire)) {
        give_back_returns();
        const std::uint32_t bell = capture_bell_.value.load(std::memory_order_acquire);
        CapturedFrame frame;
        const Result<GrabStatus> got = source_.grab(frame, kGrabTimeoutMs);
        const std::int64_t now = monotonic_ns();
        capture_alive_ns_.store(now, std::memory_order_relaxed);
        if (!got.ok() || *got == GrabStatus::kTimeout) {
            // No picture for a while: wake the display so it can say so over the last one.
            if (now - last_frame_ns > kIdleAfterNs && now - idle_rung_ns > kIdleAfterNs) {
                idle_rung_ns = now;
                display_bell_.ring();
            }
        }
        if (!got.ok()) {
            // Recovering is the source's own business (a live camera is wrapped in a
            // ReopeningSource, which closes the device only once every frame is back). An error
            // that reaches the pipeline ends the stream: the pipeline never stops or restarts a
            // source while stages hold its frames.
            source_errors_.fetch_add(1, std::memory_order_relaxed);
            spdlog::error("capture: {}", got.message());
            source_error_ = got.message();
            end_of_stream();
            return;
        }
        switch (*got) {
            case GrabStatus::kTimeout: continue;
            case GrabStatus::kStarved:
                // Every buffer is out: wait for one to come back.
                if (held_.load(std::memory_order_relaxed) > 0)
                    capture_bell_.value.wait(bell, std::memory_order_acquire);
                continue;
            case GrabStatus::kEnd: end_of_stream(); return;
            case GrabStatus::kFrame: break;
        }
        last_frame_ns = now;
        last_captured_ns_.store(now, std::memory_order_relaxed);
        frame.times.dequeue_ns = now;
        held_.fetch_add(1, std::memory_order_relaxed);
        captured_.fetch_add(1, std::memory_order_relaxed);
        dropped_source_.fetch_add(frame.dropped_before, std::memory_order_relaxed);
        if (mode_ == Mode::kLossless) {
            bool pushed = to_vision_.try_push(frame);
            while (!pushed && !stop_.load(std::memory_order_acquire)) {
                const std::uint32_t b = capture_bell_.value.load(std::memory_order_acquire);
                give_back_returns();
                pushed = to_vision_.try_push(frame);
                if (!pushed) capture_bell_.value.wait(b, std::memory_order_acquire);
            }
            if (!pushed) {
                source_.release(frame);
                held_.fetch_sub(1, std::memory_order_relaxed);
                return;
            }
        } else if (!to_vision_.try_push(frame)) {
            // Vision has a full ring of older frames it will skip anyway: this one is dropped.
            source_.release(frame);
            held_.fetch_sub(1, std::memory_order_relaxed);
            dropped_vision_.fetch_add(1, std::memory_order_relaxed);
            continue;
        }
        vision_bell_.ring();
    }
}

void Pipeline::vision_loop() {
    configure_thread(params_.vision_cpu, "teleaid-vision");
    Shown out;
    // A command is applied only while its request has room: a burst of presses waits in the
    // commands ring (and the panel thread waits for room there) instead of being dropped.
    const auto apply_commands = [this] {
        CommandEvent cmd;
        while (housekeeping_.size() < housekeeping_.capacity() && commands_.try_pop(cmd)) {
            if (const auto request = vision_.apply(cmd)) (void)housekeeping_.try_push(*request);
        }
    };
    for (;;) {
        const std::uint32_t bell = vision_bell_.value.load(std::memory_order_acquire);
        if (stop_.load(std::memory_order_acquire)) {
            // What the panel asked for before the stop is still applied, so that its saves reach
            // the housekeeping ring (the owner drains it after stop()), even with no frame yet.
            apply_commands();
            return;
        }
        while (std::optional<Goal>* goal = goals_.front()) {
            vision_.set_goal(*goal);
            goals_.pop();
        }
        apply_commands();
        CapturedFrame* next = to_vision_.front();
        if (!next) {
            if (source_ended_.load(std::memory_order_acquire) && !to_vision_.front()) {
                vision_ended_.store(true, std::memory_order_release);
                display_bell_.ring();
                return;
            }
            vision_bell_.value.wait(bell, std::memory_order_acquire);
            continue;
        }
        CapturedFrame frame = *next;
        to_vision_.pop();
        if (mode_ == Mode::kLive) {
            // The newest frame wins: older ones go straight back.
            while (CapturedFrame* newer = to_vision_.front()) {
                (void)vision_returns_.try_push(frame);
                dropped_vision_.fetch_add(1, std::memory_order_relaxed);
                frame = *newer;
                to_vision_.pop();
            }
        }
        capture_bell_.ring();
        frame.times.vision_start_ns = monotonic_ns();
        // Testing: a slow or stalled vision step, in slices so that stop() still gets through.
        for (int left = vision_delay_us_.load(std::memory_order_relaxed);
             left > 0 && !stop_.load(std::memory_order_acquire); left -= 10'000)
            std::this_thread::sleep_for(std::chrono::microseconds(std::min(left, 10'000)));
        out.frame = frame;
        vision_.process(out.frame, out.aid);
        out.frame.times.vision_end_ns = monotonic_ns();
        processed_.fetch_add(1, std::memory_order_relaxed);
        if (observer_) observer_->processed(out.frame, out.aid);
        if (mode_ == Mode::kLossless) {
            while (!to_display_.try_push(out)) {
                if (stop_.load(std::memory_order_acquire)) {
                    (void)vision_returns_.try_push(out.frame);
                    capture_bell_.ring();
                    return;
                }
                // Only replays wait here, never a live camera.
                std::this_thread::sleep_for(std::chrono::microseconds(200));
            }
        } else if (!to_display_.try_push(out)) {
            (void)vision_returns_.try_push(out.frame);
            dropped_display_.fetch_add(1, std::memory_order_relaxed);
            capture_bell_.ring();
            continue;
        }
        display_bell_.ring();
    }
}

void Pipeline::display_loop() {
    configure_thread(params_.display_cpu, "teleaid-display");
    AidFrame last_aid;
    bool have_last = false;
    bool idle_told = false;
    // Recent averages for the on-screen readout.
    double fps = 0.0, latency_ms = 0.0;
    std::int64_t previous_shown_ns = 0;
    for (;;) {
        const std::uint32_t bell = display_bell_.value.load(std::memory_order_acquire);
        if (stop_.load(std::memory_order_acquire)) return;
        Shown* next = to_display_.front();
        if (!next) {
            if (vision_ended_.load(std::memory_order_acquire) && !to_display_.front()) {
                finished_.store(true, std::memory_order_release);
                finished_bell_.ring();
                capture_bell_.ring();
                return;
            }
            const std::int64_t now = monotonic_ns();
            const std::int64_t last = last_shown_ns_.load(std::memory_order_relaxed);
            if (have_last && !idle_told && last > 0 && now - last > kIdleAfterNs) {
                last_aid.camera_ok = false;
                last_aid.now_ns = now;
                for (FrameSink* sink : sinks_) sink->idle(last_aid);
                idle_told = true;
            }
            display_bell_.value.wait(bell, std::memory_order_acquire);
            continue;
        }
        if (mode_ == Mode::kLive) {
            while (to_display_.size() > 1) {
                (void)display_returns_.try_push(next->frame);
                to_display_.pop();
                dropped_display_.fetch_add(1, std::memory_order_relaxed);
                next = to_display_.front();
            }
        }
        Shown& s = *next;
        s.aid.now_ns = monotonic_ns();
        s.aid.fps = fps;
        s.aid.latency_ms = latency_ms;
        s.aid.dropped = dropped_source_.load(std::memory_order_relaxed) +
                        dropped_vision_.load(std::memory_order_relaxed) +
                        dropped_display_.load(std::memory_order_relaxed);
        s.aid.camera_ok = true;
        for (FrameSink* sink : sinks_) {
            if (const Result<void> r = sink->consume(s.frame, s.aid); !r.ok()) {
                if (sink_errors_.fetch_add(1, std::memory_order_relaxed) == 0)
                    spdlog::error("display: {}", r.message());
            }
        }
        const std::int64_t shown = s.frame.times.shown_ns ? s.frame.times.shown_ns : monotonic_ns();
        if (previous_shown_ns > 0 && shown > previous_shown_ns) {
            const double inst = 1e9 / static_cast<double>(shown - previous_shown_ns);
            fps = fps > 0.0 ? 0.9 * fps + 0.1 * inst : inst;
        }
        previous_shown_ns = shown;
        const double lat = static_cast<double>(shown - s.frame.times.capture_ns) * 1e-6;
        latency_ms = latency_ms > 0.0 ? 0.9 * latency_ms + 0.1 * lat : lat;
        last_shown_ns_.store(shown, std::memory_order_relaxed);
        last_state_.store(static_cast<std::uint8_t>(s.aid.track.state), std::memory_order_relaxed);
        last_found_.store(static_cast<std::uint8_t>((s.aid.track.found ? 1 : 0) | (s.aid.track.degraded ? 2 : 0)),
                          std::memory_order_relaxed);
        shown_.fetch_add(1, std::memory_order_relaxed);
        last_aid = s.aid;
        have_last = true;
        idle_told = false;
        (void)display_returns_.try_push(s.frame);
        to_display_.pop();
        capture_bell_.ring();
    }
}

}  // namespace teleaid
