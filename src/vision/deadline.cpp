#include "teleaid/vision/deadline.hpp"

#include <ctime>

namespace teleaid {

std::int64_t Deadline::thread_cpu_ns() {
    timespec ts{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Deadline::Deadline(double budget_ms) {
    if (budget_ms > 0.0) at_ns_ = thread_cpu_ns() + static_cast<std::int64_t>(budget_ms * 1e6);
}

bool Deadline::passed() const {
    if (!passed_ && at_ns_ >= 0) passed_ = thread_cpu_ns() >= at_ns_;
    return passed_;
}

}  // namespace teleaid
