// Pieces shared by the file and synthetic sources: a pool of preallocated frames with a held
// flag each, the pacing of a source that waits for the pipeline rather than dropping, and the
// clock of a live synthetic camera.
// Neither is thread-safe: both belong to the capture thread.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <ctime>
#include <string>
#include <vector>

#include "teleaid/image/frame.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (returns early only on a signal).
inline void sleep_until_ns(std::int64_t deadline_ns) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {}
}

inline std::int64_t ms_to_ns(int ms) { return static_cast<std::int64_t>(ms) * 1'000'000; }

// Sleeps until `due_ns` (CLOCK_MONOTONIC) when that is at most `timeout_ms` away; otherwise
// sleeps out the timeout and returns false.
inline bool sleep_until_due_ns(std::int64_t due_ns, int timeout_ms) {
    const std::int64_t now = monotonic_ns();
    if (now < due_ns) {
        const std::int64_t limit = now + ms_to_ns(std::max(timeout_ms, 0));
        if (limit < due_ns) {
            sleep_until_ns(limit);
            return false;
        }
        sleep_until_ns(due_ns);
    }
    return true;
}

// Frames of one size, allocated once; acquire() hands out a free one, release() takes it back.
// The memory of a held frame is never freed: configure() and clear() refuse while any frame is
// held, so no stage can be left reading pixels whose pool is gone (whatever path stops the
// source: an error, a reload, a reopen).
class FramePool {
public:
    // False (and nothing changed) while frames are held. `chroma_bytes` > 0: each frame also has
    // that much chroma storage (a colour scene camera's Cb and Cr planes).
    bool configure(int count, int width, int height, std::size_t chroma_bytes = 0) {
        if (held_count_ > 0) return false;
        images_.clear();
        images_.reserve(static_cast<std::size_t>(count));
        for (int i = 0; i < count; ++i) images_.emplace_back(width, height);
        chroma_.assign(chroma_bytes > 0 ? static_cast<std::size_t>(count) : 0, std::vector<std::uint8_t>(chroma_bytes));
        held_.assign(static_cast<std::size_t>(count), false);
        return true;
    }
    // Frees the frames unless some are held (false: they stay until configure() succeeds).
    bool clear() { return configure(0, 0, 0); }
    // Index of a free frame, now held; -1 while every frame is held.
    int acquire() {
        for (std::size_t i = 0; i < held_.size(); ++i)
            if (!held_[i]) {
                held_[i] = true;
                ++held_count_;
                return static_cast<int>(i);
            }
        return -1;
    }
    // Hands a frame back unused (acquired, then nothing to put in it).
    void unacquire(int index) { release(index); }
    // False for an index that is not held (a bug in the caller).
    bool release(int index) {
        if (index < 0 || index >= static_cast<int>(held_.size()) || !held_[static_cast<std::size_t>(index)])
            return false;
        held_[static_cast<std::size_t>(index)] = false;
        --held_count_;
        return true;
    }
    bool full() const { return held_count_ == static_cast<int>(held_.size()); }
    int size() const { return static_cast<int>(images_.size()); }
    int held_count() const { return held_count_; }
    Image& image(int index) { return images_[static_cast<std::size_t>(index)]; }
    // The frame's chroma storage (configure()'s chroma_bytes; null without).
    std::uint8_t* chroma(int index) {
        return chroma_.empty() ? nullptr : chroma_[static_cast<std::size_t>(index)].data();
    }

private:
    std::vector<Image> images_;
    std::vector<std::vector<std::uint8_t>> chroma_;
    std::vector<bool> held_;
    int held_count_ = 0;
};

// What start() says when the frames of an earlier run have not all come back.
inline Error frames_still_held(const std::string& who, const FramePool& pool) {
    return make_error(who + ": cannot start: " + std::to_string(pool.held_count()) +
                      " frames of the last run are still held");
}

// Pacing of a source that never drops (files, synthetic replays): frame k is due one period
// after frame k−1; when the pipeline has fallen more than a period behind, the schedule starts
// again from now instead of handing out a burst.
class ReplayPacer {
public:
    void start(std::int64_t period_ns) {
        period_ns_ = period_ns;
        next_due_ns_ = monotonic_ns();
    }
    // Waits up to `timeout_ms` for the next frame's time. True and its time in `due_ns` when it
    // came; false on a timeout.
    bool wait(int timeout_ms, std::int64_t& due_ns) {
        if (!sleep_until_due_ns(next_due_ns_, timeout_ms)) return false;
        due_ns = next_due_ns_;
        return true;
    }
    // The frame due at `due_ns` was handed out.
    void advance() {
        next_due_ns_ += period_ns_;
        const std::int64_t now = monotonic_ns();
        if (next_due_ns_ < now - period_ns_) next_due_ns_ = now;
    }

private:
    std::int64_t period_ns_ = 0;
    std::int64_t next_due_ns_ = 0;
};

inline std::int64_t period_ns_of(double fps) { return fps > 0.0 ? static_cast<std::int64_t>(1e9 / fps + 0.5) : 0; }

// The clock of a live synthetic camera: frame k is due at start + k periods whether or not
// anyone grabs, and a grab takes the newest frame that is due (the frames passed over are
// dropped, as a real camera drops them for a slow reader).
class LiveClock {
public:
    // period_ns 0: unpaced (no frame is ever waited for).
    void start(std::int64_t period_ns) {
        period_ns_ = period_ns;
        start_ns_ = monotonic_ns();
    }
    std::int64_t period_ns() const { return period_ns_; }
    std::int64_t start_ns() const { return start_ns_; }
    std::int64_t due_ns(std::int64_t k) const { return start_ns_ + k * period_ns_; }
    // Waits up to `timeout_ms` for frame `k` to be due (false on a timeout); then moves `k` on
    // to the newest frame due, counting the frames passed over in `dropped`. Unpaced (period 0):
    // frame `k` is due at once and none is passed over.
    bool wait_newest(int timeout_ms, std::int64_t& k, std::uint32_t& dropped) const {
        if (period_ns_ <= 0) return true;
        if (!sleep_until_due_ns(due_ns(k), timeout_ms)) return false;
        const std::int64_t newest = (monotonic_ns() - start_ns_) / period_ns_;
        if (newest > k) {
            dropped = static_cast<std::uint32_t>(std::min<std::int64_t>(newest - k, UINT32_MAX));
            k = newest;
        }
        return true;
    }

private:
    std::int64_t period_ns_ = 0;
    std::int64_t start_ns_ = 0;
};

}  // namespace teleaid
