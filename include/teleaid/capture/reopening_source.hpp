// Keeps a live source going through a camera that vanishes: wraps any Source and, when its
// grab() fails (or, live, gives no frame for stall_ms), logs it once, waits until the pipeline
// has released every frame it holds, stops the source, and tries start() again with
// exponential backoff, returning kTimeout meanwhile. The pipeline sees a camera that paused.
//
// Sequence numbers stay increasing across a reopen (the driver starts again at 0).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "teleaid/capture/backoff.hpp"
#include "teleaid/capture/source.hpp"

namespace teleaid {

struct ReopenOptions {
    int backoff_min_ms = 100;   // first retry after this long (Backoff, backoff.hpp)
    int backoff_max_ms = 5000;  // the wait doubles up to this
    int stall_ms = 2000;        // live sources: no frame for this long counts as vanished (0: never)
};

// Threading: like the wrapped source, every method from the capture thread; reconnects() and
// connected() may be read from any thread.
class ReopeningSource final : public Source {
public:
    ReopeningSource(std::unique_ptr<Source> inner, ReopenOptions options);
    ~ReopeningSource() override;

    // The first start() is the inner source's: its error (a missing camera at start-up) is
    // returned, not retried.
    Result<void> start() override;
    void stop() override;
    // Never an Error while the inner source can be retried: kTimeout while it is away.
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override;
    void release(const CapturedFrame& frame) override;

    int buffer_count() const override { return inner_->buffer_count(); }
    int width() const override { return inner_->width(); }
    int height() const override { return inner_->height(); }
    bool live() const override { return inner_->live(); }
    std::string describe() const override { return inner_->describe(); }
    std::optional<FrameTruth> truth(const CapturedFrame& frame) const override { return inner_->truth(frame); }

    int reconnects() const { return reconnects_.load(std::memory_order_relaxed); }
    bool connected() const { return connected_.load(std::memory_order_relaxed); }
    Source& inner() { return *inner_; }

private:
    enum class State { kStopped, kStreaming, kDraining, kWaiting };

    // Starts the reopen: logs `why` (once per outage) and drains.
    void lose(const std::string& why);
    // Sleeps until `deadline_ns` or `timeout_ms` from now, whichever is first.
    static void wait_until(std::int64_t deadline_ns, int timeout_ms);

    std::unique_ptr<Source> inner_;
    ReopenOptions options_;
    State state_ = State::kStopped;
    int held_ = 0;
    Backoff backoff_;
    int attempts_ = 0;
    std::int64_t next_attempt_ns_ = 0;
    std::int64_t lost_at_ns_ = 0;
    std::int64_t last_frame_ns_ = 0;
    std::string last_failure_;
    std::uint64_t next_sequence_ = 0;   // the next sequence handed out
    std::int64_t sequence_offset_ = 0;  // added to the inner source's sequence
    bool resync_sequence_ = false;      // the first frame after a reopen sets the offset
    std::atomic<int> reconnects_{0};
    std::atomic<bool> connected_{false};
};

}  // namespace teleaid
