// A frame's time budget. A real-time stage needs a bounded worst case: a frame full of rings (the
// calibration grid) would otherwise take the detector hundreds of milliseconds. Its loops over
// candidates ask passed() before each step and stop once it has; the frame is then not found.
//
// The budget is the calling thread's CPU time, not the wall clock: it bounds the detector's own
// work, so a detection gives the same answer on a loaded machine as on a quiet one (preemption
// is the scheduler's business; the service's vision thread runs SCHED_FIFO on the box).
#pragma once

#include <cstdint>

namespace teleaid {

class Deadline {
public:
    Deadline() = default;  // never passes
    // From now, `budget_ms` of this thread's CPU time; <= 0: never passes.
    explicit Deadline(double budget_ms);

    // Sticky: once passed, stays passed (and stops reading the clock).
    bool passed() const;
    // For tight loops: reads the clock only every `stride`-th call.
    bool passed_every(unsigned stride) const { return passed_ || (++calls_ % stride == 0 && passed()); }

    // Whether a passed() call has found the budget spent (no clock read).
    bool expired() const { return passed_; }

    static std::int64_t thread_cpu_ns();

private:
    std::int64_t at_ns_ = -1;  // < 0: none
    mutable bool passed_ = false;
    mutable unsigned calls_ = 0;
};

}  // namespace teleaid
