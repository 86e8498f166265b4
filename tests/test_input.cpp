// The button panel: debounce and short/long presses (pure, with scripted edges), the button
// map from the config, the scripted, keyboard and GPIO sources.
#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "teleaid/config/config.hpp"
#include "teleaid/devices/make_command_source.hpp"
#include "teleaid/input/button_map.hpp"
#include "teleaid/input/debounce.hpp"
#include "teleaid/input/gpio_buttons.hpp"
#include "teleaid/input/keyboard_input.hpp"
#include "teleaid/input/scripted_input.hpp"

namespace teleaid {
namespace {

constexpr std::int64_t kMs = 1'000'000;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Feeds (ms, line, level) edges, then lets time run far past the last one.
std::vector<Press> run_edges(Debouncer& d, const std::vector<std::tuple<int, int, int>>& edges) {
    std::vector<Press> out;
    for (const auto& [ms, line, level] : edges) d.feed({line, level != 0, ms * kMs}, out);
    d.advance(1'000'000 * kMs, out);
    return out;
}

// ---------------------------------------------------------------- debounce

TEST(Debounce, CleanPressWithoutLongCommandFiresAtThePressEdge) {
    Debouncer d({20, 800}, {false});
    std::vector<Press> out;
    d.feed({0, true, 100 * kMs}, out);
    EXPECT_TRUE(out.empty()) << "not stable yet";
    ASSERT_EQ(d.next_deadline_ns(), 120 * kMs);
    d.advance(119 * kMs, out);
    EXPECT_TRUE(out.empty());
    d.advance(120 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].kind, PressKind::kShort);
    EXPECT_EQ(out[0].time_ns, 100 * kMs);
    d.feed({0, false, 300 * kMs}, out);
    d.advance(400 * kMs, out);
    EXPECT_EQ(out.size(), 1u) << "the release of a press-only button is no second press";
    EXPECT_FALSE(d.next_deadline_ns().has_value());
}

TEST(Debounce, BouncesShorterThanTheDebounceGiveOnePress) {
    // Contact bounce on press and on release, every gap under 20 ms.
    const std::vector<std::tuple<int, int, int>> edges = {
        {100, 0, 1}, {102, 0, 0}, {105, 0, 1}, {109, 0, 0}, {115, 0, 1},   // press, bouncing
        {300, 0, 0}, {304, 0, 1}, {306, 0, 0}, {319, 0, 1}, {321, 0, 0}};  // release, bouncing
    {
        Debouncer d({20, 800}, {false});
        const auto presses = run_edges(d, edges);
        ASSERT_EQ(presses.size(), 1u);
        EXPECT_EQ(presses[0].kind, PressKind::kShort);
        EXPECT_EQ(presses[0].time_ns, 115 * kMs) << "stamped with the edge that began the stable level";
    }
    {
        Debouncer d({20, 800}, {true});  // with a long command: known at the release
        const auto presses = run_edges(d, edges);
        ASSERT_EQ(presses.size(), 1u);
        EXPECT_EQ(presses[0].kind, PressKind::kShort);
        EXPECT_EQ(presses[0].time_ns, 321 * kMs);
    }
    {
        Debouncer d({0, 800}, {false});  // without debounce every bounce is a press
        EXPECT_EQ(run_edges(d, edges).size(), 5u);
    }
}

TEST(Debounce, AGlitchShorterThanTheDebounceIsNoPress) {
    Debouncer d({20, 800}, {false, true});
    const auto presses = run_edges(d, {{100, 0, 1}, {119, 0, 0}, {200, 1, 1}, {205, 1, 0}});
    EXPECT_TRUE(presses.empty());
}

TEST(Debounce, LongPressesAreToldFromShortOnes) {
    Debouncer d({20, 800}, {true});
    std::vector<Press> out;
    d.feed({0, true, 1000 * kMs}, out);
    d.advance(1799 * kMs, out);
    EXPECT_TRUE(out.empty());
    EXPECT_EQ(d.next_deadline_ns(), 1800 * kMs);
    d.advance(1800 * kMs, out);
    ASSERT_EQ(out.size(), 1u) << "a long press fires while still held";
    EXPECT_EQ(out[0].kind, PressKind::kLong);
    EXPECT_EQ(out[0].time_ns, 1800 * kMs);
    d.feed({0, false, 2500 * kMs}, out);
    d.advance(3000 * kMs, out);
    EXPECT_EQ(out.size(), 1u) << "no short press at the release of a long one";

    out.clear();
    d.feed({0, true, 4000 * kMs}, out);
    d.feed({0, false, 4500 * kMs}, out);
    d.advance(5000 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].kind, PressKind::kShort);
    EXPECT_EQ(out[0].time_ns, 4500 * kMs);
}

TEST(Debounce, AGlitchDuringALongHoldKeepsItOneLongPress) {
    Debouncer d({20, 800}, {true});
    const auto presses = run_edges(d, {{0, 0, 1}, {500, 0, 0}, {505, 0, 1}, {1200, 0, 0}});
    ASSERT_EQ(presses.size(), 1u);
    EXPECT_EQ(presses[0].kind, PressKind::kLong);
    EXPECT_EQ(presses[0].time_ns, 800 * kMs);
}

TEST(Debounce, AReleaseJustBeforeTheLongDeadlineIsAShortPress) {
    // Released at 790 ms; the release only settles at 810 ms, after the 800 ms deadline.
    Debouncer d({20, 800}, {true});
    std::vector<Press> out;
    d.feed({0, true, 0}, out);
    d.feed({0, false, 790 * kMs}, out);
    d.advance(800 * kMs, out);
    EXPECT_TRUE(out.empty()) << "undecided while the release settles";
    d.advance(810 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].kind, PressKind::kShort);
    EXPECT_EQ(out[0].time_ns, 790 * kMs);
}

TEST(Debounce, LinesAreIndependentAndPressesComeInTimeOrder) {
    Debouncer d({20, 800}, {false, false, true});
    std::vector<Press> out;
    d.feed({0, true, 100 * kMs}, out);
    d.feed({1, true, 105 * kMs}, out);
    d.feed({2, true, 110 * kMs}, out);
    d.feed({2, false, 300 * kMs}, out);  // this advance settles lines 0, 1 and 2 together
    d.advance(1000 * kMs, out);
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[0].line, 0);
    EXPECT_EQ(out[1].line, 1);
    EXPECT_EQ(out[2].line, 2);
    for (std::size_t i = 1; i < out.size(); ++i) EXPECT_LE(out[i - 1].time_ns, out[i].time_ns);
}

TEST(Debounce, AnEdgeFromThePastIsTakenAsNow) {
    Debouncer d({20, 800}, {false});
    std::vector<Press> out;
    d.advance(500 * kMs, out);
    d.feed({0, true, 100 * kMs}, out);  // older than what was seen
    d.advance(519 * kMs, out);
    EXPECT_TRUE(out.empty());
    d.advance(520 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].time_ns, 500 * kMs);
}

TEST(Debounce, AButtonHeldAtStartCountsOnlyAfterItsRelease) {
    Debouncer d({20, 800}, {true});
    d.hold_without_press(0, 0);
    std::vector<Press> out;
    d.advance(5000 * kMs, out);
    d.feed({0, false, 6000 * kMs}, out);
    d.advance(7000 * kMs, out);
    EXPECT_TRUE(out.empty());
    d.feed({0, true, 8000 * kMs}, out);
    d.feed({0, false, 8100 * kMs}, out);
    d.advance(9000 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].kind, PressKind::kShort);
}

// Random presses, each wrapped in random bounce bursts shorter than the debounce: exactly the
// clean presses come out, with the right kinds.
TEST(Debounce, RandomBounceBurstsNeverChangeThePresses) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 200; ++trial) {
        Debouncer d({20, 800}, {true});
        std::vector<Press> out;
        std::vector<PressKind> expected;
        std::int64_t t = 50 * kMs;
        const auto burst = [&](bool final_level) {
            // An odd number of edges ending on `final_level`, all within 19 ms of each other.
            const int bounces = static_cast<int>(rng() % 4) * 2;
            for (int b = 0; b < bounces; ++b) {
                d.feed({0, b % 2 == 0 ? final_level : !final_level, t}, out);
                t += static_cast<std::int64_t>(1 + rng() % 18) * kMs / 2;
            }
            d.feed({0, final_level, t}, out);
        };
        for (int p = 0; p < 5; ++p) {
            const std::int64_t held_ms = 40 + static_cast<std::int64_t>(rng() % 1500);
            if (held_ms > 780 && held_ms < 830) continue;  // too near the threshold to call by hand
            burst(true);
            const std::int64_t pressed = t;
            t = pressed + held_ms * kMs;
            burst(false);
            expected.push_back(t - pressed >= 800 * kMs ? PressKind::kLong : PressKind::kShort);
            t += static_cast<std::int64_t>(50 + rng() % 300) * kMs;
        }
        d.advance(t + 10'000 * kMs, out);
        ASSERT_EQ(out.size(), expected.size()) << "trial " << trial;
        for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].kind, expected[i]) << "trial " << trial;
    }
}

// ---------------------------------------------------------------- button map and config

std::vector<ButtonBinding> panel() {
    return {{"5", "toggle_crosshairs", "toggle_wireframe", "c", "w", 0},
            {"BTN_GOAL", "set_goal_to_current", "save_goal", "g", "s", 0},
            {"", "snapshot", "", "space", "", 0}};
}

TEST(ButtonMap, ResolvesCommandsKeysAndLongPresses) {
    auto map = ButtonMap::from_bindings(panel());
    ASSERT_TRUE(map.ok()) << map.message();
    EXPECT_EQ(map->size(), 3);
    EXPECT_EQ(map->waits_for_long(), (std::vector<bool>{true, true, false}));
    EXPECT_EQ(map->command_for({0, PressKind::kShort, 0}), Command::kToggleCrosshairs);
    EXPECT_EQ(map->command_for({0, PressKind::kLong, 0}), Command::kToggleWireframe);
    EXPECT_EQ(map->command_for({2, PressKind::kLong, 0}), Command::kSnapshot) << "no long command: the short one";
    EXPECT_EQ(map->command_for_key('g'), Command::kSetGoalToCurrent);
    EXPECT_EQ(map->command_for_key('s'), Command::kSaveGoal);
    EXPECT_EQ(map->command_for_key(' '), Command::kSnapshot);
    EXPECT_FALSE(map->command_for_key('x').has_value());
    EXPECT_EQ(map->index_of_line("BTN_GOAL"), 1);
    EXPECT_FALSE(map->index_of_line("").has_value());
}

TEST(ButtonMap, RefusesWhatCannotWork) {
    auto b = panel();
    b[0].command = "toggle_everything";
    EXPECT_TRUE(contains(ButtonMap::from_bindings(b).message(), "unknown command 'toggle_everything'"));
    b = panel();
    b[1].line = "5";
    EXPECT_TRUE(contains(ButtonMap::from_bindings(b).message(), "line '5' is already bound by button 1"));
    b = panel();
    b[2].key = "g";
    EXPECT_TRUE(contains(ButtonMap::from_bindings(b).message(), "key 'g' is already bound"));
    b = panel();
    b[2].long_key = "x";
    EXPECT_TRUE(contains(ButtonMap::from_bindings(b).message(), "long_key 'x' given without a long_command"));
    b = panel();
    b[2].key = "";
    EXPECT_TRUE(contains(ButtonMap::from_bindings(b).message(), "needs a line or a key"));
    b = panel();
    b[0].key = "ctrl-x";
    EXPECT_TRUE(contains(ButtonMap::from_bindings(b).message(), "unknown key 'ctrl-x'"));
}

TEST(ButtonMap, EveryCommandNameRoundTrips) {
    for (int i = 0; i < static_cast<int>(Command::kCount); ++i) {
        const auto c = static_cast<Command>(i);
        EXPECT_EQ(command_from_string(to_string(c)), c) << to_string(c);
    }
    for (const char* k : {"a", "Z", "+", "space", "enter", "up", "left", "escape"})
        EXPECT_EQ(key_to_string(*key_from_string(k)), k);
}

const char* kButtonsToml = R"(
[buttons]
kind = "script"
script = "panel.txt"
debounce_ms = 15
long_press_ms = 600
threshold_offset_step = 3

[[buttons.button]]
line = 5
command = "toggle_crosshairs"
long_command = "toggle_wireframe"
key = "c"

[[buttons.button]]
line = "BTN_GOAL"
command = "set_goal_to_current"
long_command = "save_goal"
key = "g"
long_key = "G"
)";

TEST(ButtonsConfig, ReadsTheButtonTables) {
    auto c = parse_config(kButtonsToml, "box.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    const InputParams& p = c->input;
    EXPECT_EQ(p.kind, InputParams::Kind::script);
    EXPECT_EQ(p.debounce_ms, 15);
    EXPECT_EQ(p.long_press_ms, 600);
    EXPECT_EQ(p.threshold_offset_step, 3);
    ASSERT_EQ(p.bindings.size(), 2u);
    EXPECT_EQ(p.bindings[0].line, "5");
    EXPECT_EQ(p.bindings[0].long_command, "toggle_wireframe");
    EXPECT_EQ(p.bindings[0].config_line, 9);
    EXPECT_EQ(p.bindings[1].line, "BTN_GOAL");
    EXPECT_EQ(p.bindings[1].long_key, "G");
}

TEST(ButtonsConfig, ErrorsNameTheLineAndKey) {
    const auto error_of = [](const std::string& text) {
        auto c = parse_config(text, "box.toml");
        return c.ok() ? std::string("<parsed ok>") : c.message();
    };
    std::string t = kButtonsToml;
    t.replace(t.find("\"toggle_wireframe\""), 18, "\"toggle_wirefram\"");
    EXPECT_TRUE(
        contains(error_of(t), "box.toml:12: key 'buttons.button.long_command': unknown command \"toggle_wirefram\""))
        << error_of(t);
    t = kButtonsToml;
    t.replace(t.find("key = \"g\""), 9, "key = \"c\"");
    EXPECT_TRUE(contains(error_of(t), "key 'c' is already bound")) << error_of(t);
    t = kButtonsToml;
    t.replace(t.find("line = 5"), 8, "lines = 5");
    EXPECT_TRUE(contains(error_of(t), "box.toml:10: unknown key 'buttons.button.lines'")) << error_of(t);
    t = kButtonsToml;
    t.replace(t.find("command = \"set_goal_to_current\""), 31, "");
    EXPECT_TRUE(contains(error_of(t), "key 'buttons.button.command': missing")) << error_of(t);
    EXPECT_TRUE(contains(error_of("[buttons]\ndebounce_ms = 900\nlong_press_ms = 800\n"),
                         "box.toml:3: key 'buttons.long_press_ms': must be longer than debounce_ms"));
    EXPECT_TRUE(contains(error_of("[buttons]\nkind = \"script\"\n"), "needs a script file"));
    EXPECT_TRUE(contains(error_of("[buttons]\nbutton = 3\n"), "expected [[buttons.button]] tables"));
}

// ---------------------------------------------------------------- scripted input

ButtonMap panel_map() { return ButtonMap::from_bindings(panel()).value(); }

std::unique_ptr<ScriptedInput> script(const std::string& text, bool realtime = false) {
    ScriptedInput::Options o;
    o.realtime = realtime;
    o.start_ns = realtime ? -1 : 0;
    auto s = ScriptedInput::from_text(text, "panel.txt", panel_map(), DebounceParams{20, 800}, o);
    EXPECT_TRUE(s.ok()) << s.message();
    return s.ok() ? std::move(s).value() : nullptr;
}

std::vector<CommandEvent> drain(CommandSource& s) {
    std::vector<CommandEvent> all;
    for (int i = 0; i < 1000; ++i) {
        auto r = s.wait(1000, all);
        EXPECT_TRUE(r.ok()) << r.message();
        if (!r.ok() || r.value() == WaitStatus::kEnd) break;
    }
    return all;
}

TEST(ScriptedInput, BouncingEdgesThroughTheDebounceBecomeCommands) {
    auto s = script(R"(# a bouncy short press of line 5, a long press of BTN_GOAL, a key and a command
1000 5 1
1003 5 0
1006 5 1
1200 5 0
1204 5 1
1207 5 0
2000 press BTN_GOAL 1000
2500 key space   # while the goal button is held
4000 command next_goal
)");
    ASSERT_TRUE(s);
    ASSERT_TRUE(s->start().ok());
    const auto cmds = drain(*s);
    ASSERT_EQ(cmds.size(), 4u);
    EXPECT_EQ(cmds[0].command, Command::kToggleCrosshairs);
    EXPECT_EQ(cmds[0].time_ns, 1207 * kMs);
    EXPECT_EQ(cmds[1].command, Command::kSnapshot);
    EXPECT_EQ(cmds[1].time_ns, 2500 * kMs);
    EXPECT_EQ(cmds[2].command, Command::kSaveGoal) << "the long command of BTN_GOAL";
    EXPECT_EQ(cmds[2].time_ns, 2800 * kMs);
    EXPECT_EQ(cmds[3].command, Command::kNextGoal);
}

TEST(ScriptedInput, AButtonStillHeldAtTheEndCountsAsLong) {
    auto s = script("100 5 1\n");
    ASSERT_TRUE(s && s->start().ok());
    const auto cmds = drain(*s);
    ASSERT_EQ(cmds.size(), 1u);
    EXPECT_EQ(cmds[0].command, Command::kToggleWireframe);
}

TEST(ScriptedInput, ParseErrorsNameTheFileAndLine) {
    const auto error_of = [](const std::string& text) {
        auto s = ScriptedInput::from_text(text, "panel.txt", panel_map(), {}, {});
        return s.ok() ? std::string("<parsed ok>") : s.message();
    };
    EXPECT_EQ(error_of("# fine\n100 press 5\n-4 5 1\n"),
              "panel.txt:3: expected a time in ms from 0 to 1000000000, got '-4'");
    // Times beyond what the ns clock holds are refused, not overflowed (issue 16).
    EXPECT_TRUE(
        contains(error_of("9223372036854775807 command save_goal\n"), "panel.txt:1: expected a time in ms from 0 to"));
    EXPECT_TRUE(contains(error_of("1000000001 command save_goal\n"), "panel.txt:1: expected a time in ms"));
    EXPECT_TRUE(
        contains(error_of("100 press 5 9223372036854775000\n"), "panel.txt:1: expected a duration in ms from 0 to"));
    EXPECT_EQ(error_of("1000000000 command save_goal\n"), "<parsed ok>");
    EXPECT_TRUE(contains(error_of("100 7 1\n"), "panel.txt:1: line '7' is not bound to a button (bound: 5, BTN_GOAL)"));
    EXPECT_TRUE(contains(error_of("\n100 command fly\n"), "panel.txt:2: unknown command 'fly'"));
    EXPECT_TRUE(contains(error_of("100 5 2\n"), "panel.txt:1: expected"));
    EXPECT_TRUE(contains(error_of("100 press 5 x\n"), "expected a duration"));
    EXPECT_TRUE(contains(error_of("100 key ctrl\n"), "unknown key 'ctrl'"));
    auto f = ScriptedInput::from_file("/nonexistent/panel.txt", panel_map(), {}, {});
    EXPECT_TRUE(contains(f.message(), "/nonexistent/panel.txt: cannot open the input script"));
}

TEST(ScriptedInput, RealTimeDeliversAndWakeReturnsAtOnce) {
    auto s = script("0 command toggle_tracking\n20 press 5 30\n60000 command snapshot\n", true);
    ASSERT_TRUE(s && s->start().ok());
    std::vector<CommandEvent> out;
    while (out.size() < 2) {
        auto r = s->wait(5000, out);
        ASSERT_TRUE(r.ok()) << r.message();
        ASSERT_NE(r.value(), WaitStatus::kEnd);
    }
    EXPECT_EQ(out[0].command, Command::kToggleTracking);
    EXPECT_EQ(out[1].command, Command::kToggleCrosshairs);
    // The next event is a minute away: a wake from another thread ends the wait.
    std::thread waker([&] { s->wake(); });
    auto r = s->wait(-1, out);
    waker.join();
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r.value(), WaitStatus::kWoken);
    EXPECT_EQ(out.size(), 2u);
}

// ---------------------------------------------------------------- keyboard

TEST(KeyboardInput, DecodesArrowsAndEnter) {
    const unsigned char bytes[] = {'c', 0x1b, '[', 'A', '\n', 0x1b, 'O', 'D', 0x1b};
    std::vector<int> keys;
    KeyboardInput::decode_keys(bytes, sizeof bytes, keys);
    EXPECT_EQ(keys, (std::vector<int>{'c', kKeyUp, '\r', kKeyLeft, 0x1b}));
}

TEST(KeyboardInput, KeysFromAPipeBecomeCommandsAndEofEnds) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const std::string path = "/proc/self/fd/" + std::to_string(fds[0]);
    KeyboardInput k(path, panel_map());
    ASSERT_TRUE(k.start().ok());
    EXPECT_FALSE(k.raw_mode()) << "a pipe is no terminal";
    ASSERT_EQ(::write(fds[1], "cxs ", 4), 4);
    ::close(fds[1]);
    std::vector<CommandEvent> out;
    auto r = k.wait(1000, out);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_EQ(r.value(), WaitStatus::kCommands);
    ASSERT_EQ(out.size(), 3u) << "'x' is bound to nothing";
    EXPECT_EQ(out[0].command, Command::kToggleCrosshairs);
    EXPECT_EQ(out[1].command, Command::kSaveGoal);
    EXPECT_EQ(out[2].command, Command::kSnapshot);
    r = k.wait(1000, out);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r.value(), WaitStatus::kEnd);
    k.stop();
    ::close(fds[0]);
}

TEST(KeyboardInput, ATerminalGoesRawAndIsRestored) {
    const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0) GTEST_SKIP() << "no pseudo-terminals";
    const std::string slave = ::ptsname(master);
    const int probe = ::open(slave.c_str(), O_RDWR | O_NOCTTY);  // keeps the pty alive and lets us look
    ASSERT_GE(probe, 0);
    termios before{};
    ASSERT_EQ(::tcgetattr(probe, &before), 0);
    ASSERT_TRUE(before.c_lflag & ICANON);
    {
        KeyboardInput k(slave, panel_map());
        ASSERT_TRUE(k.start().ok());
        EXPECT_TRUE(k.raw_mode());
        termios during{};
        ASSERT_EQ(::tcgetattr(probe, &during), 0);
        EXPECT_FALSE(during.c_lflag & ICANON);
        EXPECT_FALSE(during.c_lflag & ECHO);
        EXPECT_TRUE(during.c_lflag & ISIG) << "Ctrl-C must still stop the program";
        ASSERT_EQ(::write(master, "g", 1), 1);
        std::vector<CommandEvent> out;
        auto r = k.wait(2000, out);
        ASSERT_TRUE(r.ok()) << r.message();
        ASSERT_EQ(out.size(), 1u) << "one key, no Enter needed";
        EXPECT_EQ(out[0].command, Command::kSetGoalToCurrent);
    }  // destructor restores
    termios after{};
    ASSERT_EQ(::tcgetattr(probe, &after), 0);
    EXPECT_EQ(after.c_lflag, before.c_lflag);
    EXPECT_EQ(after.c_iflag, before.c_iflag);
    ::close(probe);
    ::close(master);
}

// ---------------------------------------------------------------- GPIO

std::vector<std::string> gpio_chips() {
    std::vector<std::string> chips;
    if (DIR* d = ::opendir("/dev")) {
        while (const dirent* e = ::readdir(d))
            if (std::strncmp(e->d_name, "gpiochip", 8) == 0) chips.push_back(std::string("/dev/") + e->d_name);
        ::closedir(d);
    }
    return chips;
}

TEST(GpioButtons, AMissingChipIsReportedClearlyAndSurvived) {
    GpioOptions o;
    o.chip = "teleaid-no-such-chip";
    GpioButtons g(o, panel_map());
    auto r = g.start();
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), "GPIO chip 'teleaid-no-such-chip': cannot open")) << r.message();
    EXPECT_TRUE(contains(r.message(), "available chips:")) << r.message();
    EXPECT_TRUE(contains(r.message(), "retrying")) << r.message();
    EXPECT_EQ(g.lines_bound(), 2);
    EXPECT_EQ(g.lines_requested(), 0);
    // Still usable: waits time out, wake works, no crash.
    std::vector<CommandEvent> out;
    auto w = g.wait(0, out);
    ASSERT_TRUE(w.ok()) << w.message();
    EXPECT_EQ(w.value(), WaitStatus::kTimeout);
    g.wake();
    w = g.wait(-1, out);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w.value(), WaitStatus::kWoken);
    EXPECT_TRUE(out.empty());
}

TEST(GpioButtons, MakeCommandSourceBuildsWhatTheConfigAsks) {
    InputParams p;
    p.bindings = panel();
    auto none = make_command_source(p);
    ASSERT_TRUE(none.ok());
    EXPECT_EQ(none.value(), nullptr);
    p.kind = InputParams::Kind::gpio;
    p.chip = "teleaid-no-such-chip";
    auto gpio = make_command_source(p);
    ASSERT_TRUE(gpio.ok()) << gpio.message();
    EXPECT_TRUE(contains(gpio.value()->describe(), "GPIO buttons on teleaid-no-such-chip"));
    p.kind = InputParams::Kind::script;
    p.script = "/nonexistent/panel.txt";
    EXPECT_FALSE(make_command_source(p).ok());
    p.kind = InputParams::Kind::keyboard;
    auto kb = make_command_source(p);
    ASSERT_TRUE(kb.ok());
    EXPECT_TRUE(contains(kb.value()->describe(), "keyboard"));
}

// Only where the machine has a GPIO chip (the VM test exercises presses through gpio-sim):
// lines that do not exist are reported by name, without touching any real line.
TEST(GpioButtons, OnARealChipUnknownLinesAreNamed) {
    const auto chips = gpio_chips();
    if (chips.empty()) GTEST_SKIP() << "no /dev/gpiochip* on this machine";
    GpioOptions o;
    o.chip = chips[0];
    auto map = ButtonMap::from_bindings(
        {{"65535", "toggle_crosshairs", "", "", "", 0}, {"teleaid-no-such-line", "toggle_wireframe", "", "", "", 0}});
    ASSERT_TRUE(map.ok());
    GpioButtons g(o, std::move(map).value());
    auto r = g.start();
    if (!r.ok() && contains(r.message(), "cannot open")) GTEST_SKIP() << r.message();
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), "line '65535': no such offset")) << r.message();
    EXPECT_TRUE(contains(r.message(), "line 'teleaid-no-such-line': no line of that name")) << r.message();
    std::vector<CommandEvent> out;
    auto w = g.wait(0, out);
    ASSERT_TRUE(w.ok()) << w.message();
}

}  // namespace
}  // namespace teleaid
