#include "teleaid/pipeline/scene_capture.hpp"

#include <algorithm>
#include <chrono>

#include <pthread.h>
#include <spdlog/spdlog.h>

#include "teleaid/capture/backoff.hpp"

namespace teleaid {
namespace {

constexpr int kGrabTimeoutMs = 50;  // how often the scene thread looks at stop_ and the returns
constexpr const char* kLostSign = "SCENE CAMERA LOST";
constexpr const char* kWaitingSign = "WAITING FOR SCENE CAMERA";

// Every frame a source can have at once fits in either ring, so no push can fail: a V4L2
// source knows its buffer count only once started, and a driver may give more than asked
// (VIDEO_MAX_FRAME is 64).
constexpr int kMaxSourceBuffers = 64;
std::size_t ring_capacity(const Source& s) {
    return static_cast<std::size_t>(std::max(s.buffer_count(), kMaxSourceBuffers) + 2);
}

}  // namespace

SceneCapture::SceneCapture(std::unique_ptr<Source> source, SceneCaptureOptions options)
    : source_(std::move(source)),
      options_(options),
      name_(source_->describe()),
      to_display_(ring_capacity(*source_)),
      returns_(ring_capacity(*source_)) {}

SceneCapture::~SceneCapture() { stop(); }

void SceneCapture::start() {
    if (running_) return;
    stop_.store(false, std::memory_order_relaxed);
    failed_.store(false, std::memory_order_relaxed);
    ended_.store(false, std::memory_order_relaxed);
    last_new_ns_ = monotonic_ns();
    lost_ = false;
    running_ = true;
    thread_ = std::thread([this] { loop(); });
}

void SceneCapture::stop() {
    if (!running_) return;
    stop_.store(true, std::memory_order_release);
    thread_.join();
    running_ = false;
    // The scene thread is gone and the display done: this thread alone touches the source now.
    CapturedFrame f;
    while (to_display_.try_pop(f)) source_->release(f);
    if (have_shown_) {
        source_->release(shown_);
        have_shown_ = false;
    }
    release_returned();
    if (source_started_) source_->stop();
    source_started_ = false;
}

bool SceneCapture::wait_ms(int ms) {
    const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(ms) * 1'000'000;
    while (!stop_.load(std::memory_order_acquire)) {
        release_returned();
        const std::int64_t left = until - monotonic_ns();
        if (left <= 0) return true;
        std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::int64_t>(left, 20'000'000)));
    }
    return false;
}

void SceneCapture::release_returned() {
    CapturedFrame f;
    while (returns_.try_pop(f)) source_->release(f);
}

void SceneCapture::loop() {
    pthread_setname_np(pthread_self(), "teleaid-scene");
    const auto fail = [this](std::string why) {
        failure_ = std::move(why);
        failed_.store(true, std::memory_order_release);
    };
    Backoff backoff(options_.backoff_min_ms, options_.backoff_max_ms);
    bool said_start_failure = false;
    while (!stop_.load(std::memory_order_acquire)) {
        if (!source_started_) {
            const Result<void> r = source_->start();
            if (r.ok()) {
                source_started_ = true;
                backoff.reset();
                if (said_start_failure) spdlog::info("scene camera {}: started", name_);
                continue;
            }
            if (!source_->live()) {
                fail(r.message());
                break;
            }
            // A live camera missing at start: retried, said once.
            if (!said_start_failure)
                spdlog::warn("scene camera {}: {} (retrying; the wrist view and the aid go on)", name_, r.message());
            said_start_failure = true;
            if (!wait_ms(backoff.next_wait_ms())) break;
            continue;
        }
        release_returned();
        CapturedFrame frame;
        const Result<GrabStatus> got = source_->grab(frame, kGrabTimeoutMs);
        if (!got.ok()) {
            // A live source inside a ReopeningSource never gets here; a file's damaged frame does.
            fail(got.message());
            break;
        }
        switch (*got) {
            case GrabStatus::kTimeout: continue;
            case GrabStatus::kStarved: (void)wait_ms(1); continue;
            case GrabStatus::kEnd: ended_.store(true, std::memory_order_release); break;
            case GrabStatus::kFrame:
                if (frame.colour.empty())
                    frame.colour =
                        YCbCrView::mono(frame.luma.data, frame.luma.width, frame.luma.height, frame.luma.stride);
                frames_.fetch_add(1, std::memory_order_relaxed);
                // The ring holds every buffer, so this fails only if the source has more than it says.
                if (!to_display_.try_push(frame)) source_->release(frame);
                continue;
        }
        break;  // kEnd
    }
    // What the display hands back from now on is released by stop().
}

SceneShown SceneCapture::newest(std::int64_t now_ns) {
    bool got = false;
    while (CapturedFrame* f = to_display_.front()) {
        // returns_ holds every buffer the source has, so this always succeeds.
        if (have_shown_) (void)returns_.try_push(shown_);
        shown_ = *f;
        have_shown_ = true;
        to_display_.pop();
        got = true;
    }
    const std::int64_t gap_ns = now_ns - last_new_ns_;  // before this picture
    if (got) last_new_ns_ = now_ns;
    const bool failed = failed_.load(std::memory_order_acquire);
    const bool ended = ended_.load(std::memory_order_acquire);
    const std::int64_t silent_ns = now_ns - last_new_ns_;
    const bool stalled =
        !ended && options_.stall_ms > 0 && silent_ns > static_cast<std::int64_t>(options_.stall_ms) * 1'000'000;
    const bool lost = failed || stalled;
    if (lost != lost_) {
        if (!lost)
            spdlog::info("scene camera {}: back after {:.1f} s", name_, static_cast<double>(gap_ns) * 1e-9);
        else if (failed)
            spdlog::warn("scene camera {}: {} (the scene area says so; the wrist view and the aid go on)", name_,
                         failure_);
        else
            spdlog::warn(
                "scene camera {}: no picture for {} ms (the scene area says so; the wrist view and the aid go on)",
                name_, options_.stall_ms);
        lost_ = lost;
        lost_shown_.store(lost, std::memory_order_relaxed);
    }
    if (lost) {
        // Not shown, so given back: a ReopeningSource reopens only once every frame is back.
        hand_back();
        return SceneShown{YCbCrView{}, kLostSign};
    }
    if (!have_shown_) return SceneShown{YCbCrView{}, kWaitingSign};
    return SceneShown{shown_.colour, nullptr};
}

void SceneCapture::hand_back() {
    if (!have_shown_) return;
    (void)returns_.try_push(shown_);
    have_shown_ = false;
}

}  // namespace teleaid
