// Commands from a text file of timed events: for tests, replays and demos. Raw edges go
// through the same Debouncer as GPIO edges, so a script can reproduce bouncing contacts.
//
// Format: one event per line; '#' starts a comment; blank lines are ignored.
//   <time_ms> press <line> [<duration_ms>]  a clean press of the button on <line> (a binding's
//                                           `line` text), released after duration_ms (default 100)
//   <time_ms> <line> 0|1                    a raw edge: the line's level after it (1 = pressed)
//   <time_ms> key <key>                     a keyboard key (names as in button_map.hpp)
//   <time_ms> command <name>                a command as it is (names as in command.hpp)
// <time_ms> counts from start(), >= 0; events may come in any order (they are sorted, stably).
// Example: a bouncing press of line 5 held 1 s (a long press), then a command:
//   1000 5 1
//   1003 5 0
//   1006 5 1
//   2000 5 0
//   2500 command save_goal
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "teleaid/input/button_map.hpp"
#include "teleaid/input/command_source.hpp"
#include "teleaid/input/debounce.hpp"

namespace teleaid {

struct ScriptEvent {
    enum class Kind { kEdge, kKey, kCommand };
    Kind kind = Kind::kEdge;
    std::int64_t time_ms = 0;
    int line = 0;                       // kEdge: the binding index
    bool active = false;                // kEdge
    int key = 0;                        // kKey
    Command command = Command::kCount;  // kCommand
};

class ScriptedInput final : public CommandSource {
public:
    struct Options {
        // true: each event happens at its time after start() (a live stand-in for the panel);
        // false: wait() runs through the script at once, time only as the script says.
        bool realtime = true;
        // CLOCK_MONOTONIC ns of script time 0; < 0 takes the clock at start().
        std::int64_t start_ns = -1;
    };

    // Parse errors name "FILE:LINE:" and what is wrong.
    static Result<std::unique_ptr<ScriptedInput>> from_file(const std::string& path, ButtonMap map,
                                                            DebounceParams debounce, Options options);
    static Result<std::unique_ptr<ScriptedInput>> from_text(const std::string& text, const std::string& name,
                                                            ButtonMap map, DebounceParams debounce, Options options);

    Result<void> start() override;
    void stop() override {}
    Result<WaitStatus> wait(int timeout_ms, std::vector<CommandEvent>& out) override;
    std::string describe() const override;

    const std::vector<ScriptEvent>& events() const { return events_; }

private:
    ScriptedInput(std::string name, ButtonMap map, DebounceParams debounce, Options options,
                  std::vector<ScriptEvent> events);
    std::int64_t event_time_ns(const ScriptEvent& e) const { return start_ns_ + e.time_ms * 1'000'000; }
    void take(const ScriptEvent& e, std::vector<CommandEvent>& out);
    void emit_presses(std::vector<CommandEvent>& out);

    std::string name_;
    ButtonMap map_;
    Debouncer debouncer_;
    Options options_;
    std::vector<ScriptEvent> events_;
    std::size_t next_ = 0;
    std::int64_t start_ns_ = 0;
    bool started_ = false;
    bool flushed_ = false;
    std::vector<Press> presses_;
};

}  // namespace teleaid
