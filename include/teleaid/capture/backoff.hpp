// The one retry policy of teleaid (docs/DESIGN.md "Layering"): a device that is missing at
// start (`teleaid run`: the camera or the screen) or vanishes later (ReopeningSource) is tried
// again after min_ms, the wait doubling up to max_ms ([source] reopen_min_ms, reopen_max_ms).
// Plain value type, no clock: the caller waits.
#pragma once

#include <algorithm>

namespace teleaid {

class Backoff {
public:
    Backoff(int min_ms, int max_ms)
        : min_ms_(std::max(min_ms, 1)), max_ms_(std::max(max_ms, min_ms_)), next_ms_(min_ms_) {}

    // The wait before the next attempt; each call doubles the one after, up to max_ms.
    int next_wait_ms() {
        const int wait = next_ms_;
        next_ms_ = std::min(2 * next_ms_, max_ms_);
        return wait;
    }
    // After a success: the next failure waits min_ms again.
    void reset() { next_ms_ = min_ms_; }

    int min_ms() const { return min_ms_; }
    int max_ms() const { return max_ms_; }

private:
    int min_ms_;
    int max_ms_;
    int next_ms_;
};

}  // namespace teleaid
