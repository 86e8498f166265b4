#include "teleaid/input/debounce.hpp"

#include <algorithm>
#include <utility>

namespace teleaid {

Debouncer::Debouncer(DebounceParams params, std::vector<bool> waits_for_long)
    : params_(params),
      debounce_ns_(static_cast<std::int64_t>(std::max(params.debounce_ms, 0)) * 1'000'000),
      long_ns_(static_cast<std::int64_t>(std::max(params.long_press_ms, 0)) * 1'000'000),
      lines_(waits_for_long.size()) {
    for (std::size_t i = 0; i < lines_.size(); ++i) lines_[i].waits_for_long = waits_for_long[i];
}

// The long press is due at pressed_at + long_press, but only once it is sure the press lasted
// that long: while a raw release that began before the deadline is still settling, it may yet
// turn out to be the real release (then the press was short).
std::optional<std::int64_t> Debouncer::long_deadline(const Line& l) const {
    if (!l.stable || !l.waits_for_long || l.long_fired) return std::nullopt;
    const std::int64_t due = l.pressed_at_ns + long_ns_;
    if (l.raw != l.stable && l.raw_since_ns <= due) return std::nullopt;
    return due;
}

void Debouncer::advance_line(int index, Line& l, std::int64_t now_ns, std::vector<Press>& out) const {
    // A long press due before a pending change settles comes first.
    if (const auto due = long_deadline(l); due && now_ns >= *due) {
        out.push_back({index, PressKind::kLong, *due});
        l.long_fired = true;
    }
    if (l.raw != l.stable && now_ns >= l.raw_since_ns + debounce_ns_) {
        l.stable = l.raw;
        if (l.stable) {
            l.pressed_at_ns = l.raw_since_ns;
            l.long_fired = false;
            if (!l.waits_for_long) out.push_back({index, PressKind::kShort, l.pressed_at_ns});
        } else if (l.waits_for_long && !l.long_fired) {
            out.push_back({index, PressKind::kShort, l.raw_since_ns});
        }
    }
    // A press that settled just now may already have lasted long enough.
    if (const auto due = long_deadline(l); due && now_ns >= *due) {
        out.push_back({index, PressKind::kLong, *due});
        l.long_fired = true;
    }
}

void Debouncer::advance(std::int64_t now_ns, std::vector<Press>& out) {
    if (seen_time_ && now_ns < now_ns_) now_ns = now_ns_;
    now_ns_ = now_ns;
    seen_time_ = true;
    const std::size_t first = out.size();
    for (std::size_t i = 0; i < lines_.size(); ++i) advance_line(static_cast<int>(i), lines_[i], now_ns, out);
    // Presses of different lines completed in one step, in time order: an insertion sort,
    // stable and allocation-free (there are a handful at most).
    for (std::size_t i = first + 1; i < out.size(); ++i)
        for (std::size_t j = i; j > first && out[j].time_ns < out[j - 1].time_ns; --j) std::swap(out[j], out[j - 1]);
}

void Debouncer::feed(const RawEdge& edge, std::vector<Press>& out) {
    if (edge.line < 0 || edge.line >= line_count()) return;
    const std::int64_t t = seen_time_ ? std::max(edge.time_ns, now_ns_) : edge.time_ns;
    advance(t, out);
    Line& l = lines_[static_cast<std::size_t>(edge.line)];
    // A repeated level still restarts the stable time: the kernel reads the level after the
    // interrupt, so "active, active" means a bounce went unseen in between.
    l.raw = edge.active;
    l.raw_since_ns = t;
    advance(t, out);  // with debounce 0 the edge settles at once
}

void Debouncer::hold_without_press(int line, std::int64_t now_ns) {
    if (line < 0 || line >= line_count()) return;
    Line& l = lines_[static_cast<std::size_t>(line)];
    l.raw = l.stable = true;
    l.raw_since_ns = l.pressed_at_ns = now_ns;
    l.long_fired = true;  // neither a long press nor a short one at its release
}

std::optional<std::int64_t> Debouncer::next_deadline_ns() const {
    std::optional<std::int64_t> next;
    const auto consider = [&](std::int64_t t) { next = next ? std::min(*next, t) : t; };
    for (const Line& l : lines_) {
        if (l.raw != l.stable) consider(l.raw_since_ns + debounce_ns_);
        if (const auto due = long_deadline(l)) consider(*due);
    }
    return next;
}

}  // namespace teleaid
