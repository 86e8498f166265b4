#include "teleaid/capture/reopening_source.hpp"

#include <algorithm>

#include <spdlog/spdlog.h>

#include "teleaid/capture/frame_pool.hpp"

namespace teleaid {

ReopeningSource::ReopeningSource(std::unique_ptr<Source> inner, ReopenOptions options)
    : inner_(std::move(inner)), options_(options), backoff_(options.backoff_min_ms, options.backoff_max_ms) {}

ReopeningSource::~ReopeningSource() { stop(); }

Result<void> ReopeningSource::start() {
    stop();
    Result<void> r = inner_->start();
    if (!r) return r;
    state_ = State::kStreaming;
    connected_ = true;
    held_ = 0;
    last_frame_ns_ = monotonic_ns();
    resync_sequence_ = false;
    sequence_offset_ = 0;
    next_sequence_ = 0;
    return {};
}

void ReopeningSource::stop() {
    if (state_ == State::kStreaming || state_ == State::kDraining) inner_->stop();
    state_ = State::kStopped;
    connected_ = false;
}

void ReopeningSource::wait_until(std::int64_t deadline_ns, int timeout_ms) {
    sleep_until_ns(std::min(deadline_ns, monotonic_ns() + ms_to_ns(std::max(timeout_ms, 0))));
}

void ReopeningSource::lose(const std::string& why) {
    spdlog::warn("{}; reopening (retry after {} ms, backing off to {} ms)", why, backoff_.min_ms(), backoff_.max_ms());
    state_ = State::kDraining;
    connected_ = false;
    lost_at_ns_ = monotonic_ns();
    backoff_.reset();
    attempts_ = 0;
    last_failure_.clear();
}

Result<GrabStatus> ReopeningSource::grab(CapturedFrame& out, int timeout_ms) {
    switch (state_) {
        case State::kStopped: return make_error(inner_->describe() + ": grab() before start()");

        case State::kStreaming: {
            Result<GrabStatus> r = inner_->grab(out, timeout_ms);
            const std::int64_t now = monotonic_ns();
            if (!r) {
                lose(r.message());
                return GrabStatus::kTimeout;
            }
            if (r.value() == GrabStatus::kFrame) {
                ++held_;
                last_frame_ns_ = now;
                if (resync_sequence_) {
                    sequence_offset_ =
                        static_cast<std::int64_t>(next_sequence_) - static_cast<std::int64_t>(out.sequence);
                    resync_sequence_ = false;
                }
                out.sequence = static_cast<std::uint64_t>(static_cast<std::int64_t>(out.sequence) + sequence_offset_);
                next_sequence_ = out.sequence + 1;
            } else if (r.value() == GrabStatus::kTimeout && inner_->live() && options_.stall_ms > 0 &&
                       now - last_frame_ns_ > ms_to_ns(options_.stall_ms)) {
                lose(inner_->describe() + ": no frame for " + std::to_string((now - last_frame_ns_) / 1'000'000) +
                     " ms");
                return GrabStatus::kTimeout;
            }
            return r;
        }

        case State::kDraining:
            // Frames still in the pipeline point into the source's buffers: stop only when
            // every one is back.
            if (held_ > 0) {
                wait_until(monotonic_ns() + ms_to_ns(10), timeout_ms);
                return GrabStatus::kTimeout;
            }
            inner_->stop();
            state_ = State::kWaiting;
            next_attempt_ns_ = monotonic_ns() + ms_to_ns(backoff_.next_wait_ms());
            [[fallthrough]];

        case State::kWaiting: {
            const std::int64_t now = monotonic_ns();
            if (now < next_attempt_ns_) {
                wait_until(next_attempt_ns_, timeout_ms);
                return GrabStatus::kTimeout;
            }
            ++attempts_;
            Result<void> r = inner_->start();
            if (r) {
                spdlog::info("{}: back after {:.1f} s and {} attempt(s)", inner_->describe(),
                             static_cast<double>(monotonic_ns() - lost_at_ns_) * 1e-9, attempts_);
                state_ = State::kStreaming;
                connected_ = true;
                reconnects_.fetch_add(1, std::memory_order_relaxed);
                last_frame_ns_ = monotonic_ns();
                resync_sequence_ = true;
                return GrabStatus::kTimeout;
            }
            // The same failure over and over is logged once; a new one is logged again.
            if (r.message() != last_failure_) {
                spdlog::warn("{} (retrying every {} ms at most)", r.message(), backoff_.max_ms());
                last_failure_ = r.message();
            } else {
                spdlog::debug("{} (attempt {})", r.message(), attempts_);
            }
            next_attempt_ns_ = monotonic_ns() + ms_to_ns(backoff_.next_wait_ms());
            return GrabStatus::kTimeout;
        }
    }
    return GrabStatus::kTimeout;
}

void ReopeningSource::release(const CapturedFrame& frame) {
    if (held_ > 0) --held_;
    // Draining: the inner source is not stopped yet, so its buffers are still there.
    if (state_ == State::kStreaming || state_ == State::kDraining) inner_->release(frame);
}

}  // namespace teleaid
