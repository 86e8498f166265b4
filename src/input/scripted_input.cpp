#include "teleaid/input/scripted_input.hpp"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "teleaid/image/frame.hpp"
#include "teleaid/image/input_file.hpp"

namespace teleaid {
namespace {

// Event times are kept in ns from start() (int64): a script may run at most ~11.6 days.
constexpr long long kMaxScriptTimeMs = 1'000'000'000;

bool parse_int(const std::string& s, long long& out) {
    const char* end = s.data() + s.size();
    auto [p, ec] = std::from_chars(s.data(), end, out);
    return ec == std::errc() && p == end;
}

Result<std::vector<ScriptEvent>> parse_script(const std::string& text, const std::string& name, const ButtonMap& map) {
    std::vector<ScriptEvent> events;
    std::istringstream in(text);
    std::string raw;
    int line_no = 0;
    while (std::getline(in, raw)) {
        ++line_no;
        if (const auto hash = raw.find('#'); hash != std::string::npos) raw.resize(hash);
        std::istringstream words(raw);
        std::vector<std::string> w;
        for (std::string s; words >> s;) w.push_back(s);
        if (w.empty()) continue;
        const std::string at = name + ":" + std::to_string(line_no) + ": ";
        long long t = 0;
        if (!parse_int(w[0], t) || t < 0 || t > kMaxScriptTimeMs)
            return make_error(at + "expected a time in ms from 0 to " + std::to_string(kMaxScriptTimeMs) + ", got '" +
                              w[0] + "'");
        const auto line_index = [&](const std::string& line) -> Result<int> {
            if (const auto i = map.index_of_line(line)) return *i;
            std::string bound;
            for (const auto& b : map.bindings())
                if (!b.line.empty()) bound += (bound.empty() ? "" : ", ") + b.line;
            return make_error(at + "line '" + line + "' is not bound to a button (bound: " +
                              (bound.empty() ? std::string("none") : bound) + ")");
        };
        ScriptEvent e;
        e.time_ms = t;
        if (w.size() >= 2 && w[1] == "press") {
            if (w.size() < 3 || w.size() > 4)
                return make_error(at + "expected '<time_ms> press <line> [<duration_ms>]'");
            auto li = line_index(w[2]);
            if (!li) return li.error();
            long long duration = 100;
            if (w.size() == 4 && (!parse_int(w[3], duration) || duration < 0 || duration > kMaxScriptTimeMs))
                return make_error(at + "expected a duration in ms from 0 to " + std::to_string(kMaxScriptTimeMs) +
                                  ", got '" + w[3] + "'");
            e.kind = ScriptEvent::Kind::kEdge;
            e.line = *li;
            e.active = true;
            events.push_back(e);
            e.active = false;
            e.time_ms = t + duration;
            events.push_back(e);
        } else if (w.size() >= 2 && w[1] == "key") {
            if (w.size() != 3) return make_error(at + "expected '<time_ms> key <key>'");
            const auto k = key_from_string(w[2]);
            if (!k) return make_error(at + "unknown key '" + w[2] + "'");
            e.kind = ScriptEvent::Kind::kKey;
            e.key = *k;
            events.push_back(e);
        } else if (w.size() >= 2 && w[1] == "command") {
            if (w.size() != 3) return make_error(at + "expected '<time_ms> command <name>'");
            const auto c = command_from_string(w[2]);
            if (!c) return make_error(at + "unknown command '" + w[2] + "'");
            e.kind = ScriptEvent::Kind::kCommand;
            e.command = *c;
            events.push_back(e);
        } else if (w.size() == 3 && (w[2] == "0" || w[2] == "1")) {
            auto li = line_index(w[1]);
            if (!li) return li.error();
            e.kind = ScriptEvent::Kind::kEdge;
            e.line = *li;
            e.active = w[2] == "1";
            events.push_back(e);
        } else {
            return make_error(at +
                              "expected '<time_ms> press <line> [<ms>]', '<time_ms> <line> 0|1', "
                              "'<time_ms> key <key>' or '<time_ms> command <name>'");
        }
    }
    // By time, keeping the file's order among equal times (index as the tie-break: std::sort
    // needs no temporary buffer).
    std::vector<std::size_t> order(events.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return events[a].time_ms != events[b].time_ms ? events[a].time_ms < events[b].time_ms : a < b;
    });
    std::vector<ScriptEvent> sorted;
    sorted.reserve(events.size());
    for (const std::size_t i : order) sorted.push_back(events[i]);
    events = std::move(sorted);
    return events;
}

}  // namespace

ScriptedInput::ScriptedInput(std::string name, ButtonMap map, DebounceParams debounce, Options options,
                             std::vector<ScriptEvent> events)
    : name_(std::move(name)),
      map_(std::move(map)),
      debouncer_(debounce, map_.waits_for_long()),
      options_(options),
      events_(std::move(events)) {
    presses_.reserve(16);
}

Result<std::unique_ptr<ScriptedInput>> ScriptedInput::from_text(const std::string& text, const std::string& name,
                                                                ButtonMap map, DebounceParams debounce,
                                                                Options options) {
    auto events = parse_script(text, name, map);
    if (!events) return events.error();
    return std::unique_ptr<ScriptedInput>(
        new ScriptedInput(name, std::move(map), debounce, options, std::move(events).value()));
}

Result<std::unique_ptr<ScriptedInput>> ScriptedInput::from_file(const std::string& path, ButtonMap map,
                                                                DebounceParams debounce, Options options) {
    auto text = read_input_file(path, 1u << 20, "input script");
    if (!text) return text.error();
    return from_text(*text, path, std::move(map), debounce, options);
}

Result<void> ScriptedInput::start() {
    if (!waker_.valid()) return make_error(name_ + ": cannot create an eventfd: " + std::strerror(errno));
    start_ns_ = options_.start_ns >= 0 ? options_.start_ns : monotonic_ns();
    next_ = 0;
    flushed_ = false;
    started_ = true;
    return {};
}

std::string ScriptedInput::describe() const {
    return "script " + name_ + " (" + std::to_string(events_.size()) + " events" +
           (options_.realtime ? "" : ", not in real time") + ")";
}

void ScriptedInput::emit_presses(std::vector<CommandEvent>& out) {
    for (const Press& p : presses_) out.push_back({map_.command_for(p), p.time_ns});
    presses_.clear();
}

void ScriptedInput::take(const ScriptEvent& e, std::vector<CommandEvent>& out) {
    const std::int64_t t = event_time_ns(e);
    switch (e.kind) {
        case ScriptEvent::Kind::kEdge: debouncer_.feed({e.line, e.active, t}, presses_); break;
        case ScriptEvent::Kind::kKey:
            debouncer_.advance(t, presses_);
            emit_presses(out);
            if (const auto c = map_.command_for_key(e.key)) out.push_back({*c, t});
            break;
        case ScriptEvent::Kind::kCommand:
            debouncer_.advance(t, presses_);
            emit_presses(out);
            out.push_back({e.command, t});
            break;
    }
    emit_presses(out);
}

Result<WaitStatus> ScriptedInput::wait(int timeout_ms, std::vector<CommandEvent>& out) {
    if (!started_) return make_error(name_ + ": wait() before start()");
    if (waker_.drain()) return WaitStatus::kWoken;
    const std::size_t before = out.size();

    if (!options_.realtime) {
        while (next_ < events_.size() && out.size() == before) take(events_[next_++], out);
        if (out.size() == before && !flushed_) {
            // The script's end: let every pending level settle and every held button count.
            debouncer_.advance(std::numeric_limits<std::int64_t>::max() / 2, presses_);
            emit_presses(out);
            flushed_ = true;
        }
        return out.size() > before ? WaitStatus::kCommands : WaitStatus::kEnd;
    }

    const std::int64_t now = monotonic_ns();
    const std::int64_t limit = timeout_ms < 0 ? std::numeric_limits<std::int64_t>::max()
                                              : now + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
        const std::int64_t t_now = monotonic_ns();
        while (next_ < events_.size() && event_time_ns(events_[next_]) <= t_now) take(events_[next_++], out);
        debouncer_.advance(t_now, presses_);
        emit_presses(out);
        if (out.size() > before) return WaitStatus::kCommands;
        const auto deadline = debouncer_.next_deadline_ns();
        if (next_ >= events_.size() && !deadline) return WaitStatus::kEnd;
        std::int64_t until = limit;
        if (next_ < events_.size()) until = std::min(until, event_time_ns(events_[next_]));
        if (deadline) until = std::min(until, *deadline);
        if (t_now >= limit) return WaitStatus::kTimeout;
        const std::int64_t wait_ns = std::max<std::int64_t>(until - t_now, 0);
        pollfd pfd{waker_.fd(), POLLIN, 0};
        const int ms = static_cast<int>(std::min<std::int64_t>((wait_ns + 999'999) / 1'000'000, 1 << 30));
        const int r = ::poll(&pfd, 1, ms);
        if (r < 0 && errno == EINTR) return WaitStatus::kTimeout;
        if (r < 0) return make_error(name_ + ": poll: " + std::strerror(errno));
        if (r > 0 && waker_.drain()) return WaitStatus::kWoken;
    }
}

}  // namespace teleaid
