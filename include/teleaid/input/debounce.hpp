// Software debounce and short/long press detection for push buttons (libgpiod v1 has none).
// Pure: raw edges (line, level, timestamp) in, presses out; time only comes from the caller,
// so GPIO, scripted input and tests share the exact same logic.
//
// Rule: a line's debounced level follows its raw level once the raw level has stayed unchanged
// for `debounce_ms` (an integrating debounce: a bounce or a glitch shorter than that is ignored
// entirely). A press lasts from the edge that started the stable "active" level to the edge
// that started the stable "inactive" level.
//   - A line without a long-press command fires kShort as soon as its press is stable
//     (stamped with the press edge's time: the operator's true press time).
//   - A line with one fires kLong once the press has lasted `long_press_ms` (without waiting
//     for the release; stamped press time + long_press_ms), or kShort at a release before
//     that (stamped with the release edge's time).
// Lines are numbered 0..line_count-1 (the button map's binding index, not a GPIO offset).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

namespace teleaid {

struct DebounceParams {
    int debounce_ms = 20;     // raw level must be stable this long to count (0: no debounce)
    int long_press_ms = 800;  // a press held this long is a long press
};

struct RawEdge {
    int line = 0;
    bool active = false;       // the line's level after the edge, active-low already applied
    std::int64_t time_ns = 0;  // CLOCK_MONOTONIC (the kernel's event timestamp for GPIO)
};

enum class PressKind : std::uint8_t { kShort, kLong };

struct Press {
    int line = 0;
    PressKind kind = PressKind::kShort;
    std::int64_t time_ns = 0;  // see the rule above
};

class Debouncer {
public:
    // `waits_for_long[i]`: line i has a long-press command (so a short press is only known at
    // the release). All lines start inactive (released).
    Debouncer(DebounceParams params, std::vector<bool> waits_for_long);

    // Feeds one raw edge; presses it completes (and any whose time came before it) are
    // appended to `out` in time order. An edge older than one already seen is taken as
    // happening at the newest time seen (the clock never runs backwards here); callers
    // merging several lines should feed in timestamp order.
    void feed(const RawEdge& edge, std::vector<Press>& out);
    // Lets time pass without an edge: settles stable levels and fires long presses due by `now_ns`.
    void advance(std::int64_t now_ns, std::vector<Press>& out);
    // When advance() may next produce something (a level settling or a long press), or nullopt
    // when every line is idle. The input thread waits at most until then.
    std::optional<std::int64_t> next_deadline_ns() const;

    // Marks a line as held (e.g. a button already down when the line is requested) without a
    // press: it counts again after its release.
    void hold_without_press(int line, std::int64_t now_ns);

    // The latest raw level seen (e.g. to compare with a line's current value read back).
    bool raw_active(int line) const { return lines_[static_cast<std::size_t>(line)].raw; }
    bool pressed(int line) const { return lines_[static_cast<std::size_t>(line)].stable; }
    int line_count() const { return static_cast<int>(lines_.size()); }
    const DebounceParams& params() const { return params_; }

private:
    struct Line {
        bool raw = false;
        std::int64_t raw_since_ns = 0;  // time of the latest raw edge
        bool stable = false;
        std::int64_t pressed_at_ns = 0;  // the edge that began the current stable press
        bool long_fired = false;
        bool waits_for_long = false;
    };
    std::optional<std::int64_t> long_deadline(const Line& l) const;
    void advance_line(int index, Line& l, std::int64_t now_ns, std::vector<Press>& out) const;

    DebounceParams params_;
    std::int64_t debounce_ns_ = 0;
    std::int64_t long_ns_ = 0;
    std::int64_t now_ns_ = 0;
    bool seen_time_ = false;
    std::vector<Line> lines_;
};

}  // namespace teleaid
