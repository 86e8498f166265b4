// Goals and operator settings on disk, and what every panel command does: goal files round
// trip exactly, corrupt or mismatched ones are refused with a message and the previous goal
// stays, and a writer killed at random moments never leaves a damaged file.
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "support/log_capture.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/goal/goal_file.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/image/atomic_file.hpp"
#include "teleaid/pipeline/housekeeper.hpp"
#include "teleaid/pipeline/operator_state.hpp"
#include "teleaid/pipeline/state_file.hpp"
#include "teleaid/pipeline/vision_stage.hpp"

namespace teleaid {
namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// A fresh directory per test, removed at the end.
class TempDir {
public:
    TempDir() {
        std::string templ = ::testing::TempDir() + "teleaid_goal_XXXXXX";
        path_ = ::mkdtemp(templ.data()) ? templ : std::string();
    }
    ~TempDir() {
        std::error_code ec;
        if (!path_.empty()) std::filesystem::remove_all(path_, ec);
    }
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }

private:
    std::string path_;
};

void write_text(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string read_text(const std::string& path) {
    auto r = read_whole_file(path);
    return r.ok() ? r.value() : std::string();
}

Transform some_pose(double k) {
    return make_transform(rotation_from_pitch_yaw_roll({0.1 * k, -0.2, 0.3 + 0.01 * k}),
                          Eigen::Vector3d(10.0 + k, -20.5, 400.0 + 1.0 / 3.0));
}

Goal some_goal(double k = 1.0) {
    const Config c = default_config();
    Goal g = make_goal(some_pose(k), c.camera, c.target, 1714566896 + static_cast<std::time_t>(k));
    return g;
}

// ---------------------------------------------------------------- goal files

TEST(GoalFile, RoundTripsExactly) {
    const Goal g = some_goal();
    EXPECT_EQ(g.name, "goal-20240501-123457");
    EXPECT_EQ(g.time, "2024-05-01T12:34:57Z");
    const std::string text = goal_to_toml(g);
    auto back = parse_goal(text, "goal.toml");
    ASSERT_TRUE(back.ok()) << back.message();
    EXPECT_EQ(back->name, g.name);
    EXPECT_EQ(back->time, g.time);
    EXPECT_EQ(back->T_camera_target.matrix(), g.T_camera_target.matrix()) << "17 digits: bit-exact";
    EXPECT_EQ(back->camera.distortion, g.camera.distortion);
    EXPECT_EQ(back->camera.fx, g.camera.fx);
    EXPECT_EQ(back->camera.width, g.camera.width);
    for (int i = 0; i < kTargetPoints; ++i) EXPECT_EQ(back->target.points_mm[i], g.target.points_mm[i]);
    EXPECT_EQ(goal_to_toml(back.value()), text);
}

TEST(GoalFile, ATimeWithQuotesBackslashesOrControlCharactersRoundTrips) {
    // A goal file edited by hand (or damaged) may hold any time string; writing it back must
    // not make a file that no longer parses (found by fuzz_goal: a time full of backslashes).
    // The name is checked (letters, digits, '-', '_', '.'); the time is only shown.
    Goal g = some_goal();
    g.time = "2026-12-18T0\\\\9:00:00Z \"noon\"\tlocal\x01";
    auto back = parse_goal(goal_to_toml(g), "goal.toml");
    ASSERT_TRUE(back.ok()) << back.message() << "\n" << goal_to_toml(g);
    EXPECT_EQ(back->name, g.name);
    EXPECT_EQ(back->time, g.time);
}

TEST(GoalFile, WrittenAndReadBackThroughTheDisk) {
    TempDir dir;
    ASSERT_FALSE(dir.path().empty());
    const Config c = default_config();
    const Goal g = some_goal();
    ASSERT_TRUE(write_goal_file(dir.file("goal.toml"), g).ok());
    EXPECT_FALSE(std::filesystem::exists(dir.file(".goal.toml.tmp"))) << "no temporary left behind";
    auto back = read_goal_file(dir.file("goal.toml"), c.camera, c.target);
    ASSERT_TRUE(back.ok()) << back.message();
    EXPECT_EQ(back->T_camera_target.matrix(), g.T_camera_target.matrix());
    auto missing = read_goal_file(dir.file("none.toml"), c.camera, c.target);
    EXPECT_TRUE(contains(missing.message(), "none.toml: cannot open: No such file or directory")) << missing.message();
}

TEST(GoalFile, CorruptFilesAreRefusedWithFileAndLine) {
    const std::string good = goal_to_toml(some_goal());
    const auto error_of = [](const std::string& text) {
        auto g = parse_goal(text, "goal.toml");
        return g.ok() ? std::string("<parsed ok>") : g.message();
    };
    // Cut in half (a torn write would look like this).
    EXPECT_TRUE(contains(error_of(good.substr(0, good.size() / 2)), "goal.toml:"))
        << error_of(good.substr(0, good.size() / 2));
    EXPECT_TRUE(contains(error_of(""), "key 'teleaid_goal': missing: not a teleaid goal file"));
    EXPECT_TRUE(contains(error_of("garbage \x01\x02"), "not a valid goal file"));
    std::string t = good;
    t.replace(t.find("teleaid_goal = 1"), 16, "teleaid_goal = 2");
    EXPECT_TRUE(contains(error_of(t), "goal.toml:3: key 'teleaid_goal': unknown goal format version")) << error_of(t);
    // A rotation that is not one.
    t = good;
    const auto row = t.find("T_camera_target = [\n    [") + 25;
    t.replace(row, 1, "9");
    EXPECT_TRUE(contains(error_of(t), "goal.toml:7: key 'T_camera_target': the rotation part is not a rotation"))
        << error_of(t);
    t = good;
    t.replace(t.find("fx = "), 5, "fx = \"580\" #");
    EXPECT_TRUE(contains(error_of(t), "key 'camera.fx': expected a finite number")) << error_of(t);
    t = good;
    t.replace(t.find("[target]"), 8, "[targets]");
    EXPECT_TRUE(contains(error_of(t), "key 'targets': unknown key in a goal file")) << error_of(t);
    // A typo inside [camera] or [target] is refused, not left silently at its default (issue 16).
    t = good;
    t.replace(t.find("fy = "), 5, "fyy = ");
    EXPECT_TRUE(contains(error_of(t), "key 'camera.fyy': unknown key in a goal file")) << error_of(t);
    t = good;
    t.replace(t.find("ring_inner_diameter_mm"), 22, "ring_inner_diameter");
    EXPECT_TRUE(contains(error_of(t), "key 'target.ring_inner_diameter': unknown key in a goal file")) << error_of(t);
    t = good;
    t.replace(t.find("name = \""), 8, "name = \"../");
    EXPECT_TRUE(contains(error_of(t), "key 'name': must be letters")) << error_of(t);
}

TEST(GoalFile, AGoalTakenWithAnotherCameraOrTargetIsRefused) {
    const Config c = default_config();
    const std::string text = goal_to_toml(some_goal());
    CameraModel other = c.camera;
    other.fx = 600.0;
    auto r = parse_goal_for(text, "goal.toml", other, c.target);
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), "goal.toml:17: camera.fx = 580 in the goal, 600 in the config")) << r.message();
    EXPECT_TRUE(contains(r.message(), "taken with another camera")) << r.message();
    other = c.camera;
    other.distortion[1] = 0.0;
    r = parse_goal_for(text, "goal.toml", other, c.target);
    EXPECT_TRUE(contains(r.message(), "camera.distortion = [2] 0.08 in the goal, 0 in the config")) << r.message();
    TargetModel t = c.target;
    t.points_mm[4].x() = 10.0;
    r = parse_goal_for(text, "goal.toml", c.camera, t);
    EXPECT_TRUE(contains(r.message(), "target.points_mm = P5 (0, -31.5, 0) in the goal, (10, -31.5, 0) in the config"))
        << r.message();
    EXPECT_TRUE(parse_goal_for(text, "goal.toml", c.camera, c.target).ok());
}

TEST(AtomicFile, ReplacesAndReportsFailures) {
    TempDir dir;
    ASSERT_TRUE(write_file_atomically(dir.file("a.txt"), "one").ok());
    ASSERT_TRUE(write_file_atomically(dir.file("a.txt"), "two").ok());
    EXPECT_EQ(read_text(dir.file("a.txt")), "two");
    auto r = write_file_atomically(dir.file("missing-dir/a.txt"), "x");
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), "missing-dir/.a.txt.tmp: cannot create: No such file or directory"))
        << r.message();
    // A stale temporary (a writer killed before its rename) is simply replaced.
    write_text(dir.file(".b.txt.tmp"), "half-writ");
    ASSERT_TRUE(write_file_atomically(dir.file("b.txt"), "whole").ok());
    EXPECT_EQ(read_text(dir.file("b.txt")), "whole");
    EXPECT_FALSE(std::filesystem::exists(dir.file(".b.txt.tmp")));
}

// A child saves goals 0, 1, 2, … in a loop and is SIGKILLed at a random moment, 200 times: the
// file must always parse and be exactly one of the goals the child wrote, never older than
// the one before the kill. The kill lands anywhere in the write sequence (before the
// temporary exists, half written, written but not renamed, renamed but the directory not
// synced): after the child reports its first whole save, the kill comes at a random delay up
// to three times the measured duration of one save. tmpfs
// (/dev/shm) is used where present to keep this fast; the protocol is the same on any disk.
TEST(AtomicFile, AWriterKilledAtRandomNeverLeavesADamagedGoal) {
    TempDir fallback;
    std::string dir_path = fallback.path();
    std::string shm_template = "/dev/shm/teleaid_goal_XXXXXX";
    const bool on_shm = ::access("/dev/shm", W_OK) == 0 && ::mkdtemp(shm_template.data()) != nullptr;
    if (on_shm) dir_path = shm_template;
    const std::string path = dir_path + "/goal.toml";
    const Config c = default_config();
    const auto goal_for = [&](int n) {
        Goal g = make_goal(some_pose(n), c.camera, c.target, 1714566896 + n);
        g.name = "g-" + std::to_string(n);
        return g;
    };
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(write_goal_file(path, goal_for(0)).ok());
    const auto save_us = std::max<long long>(
        1, std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count() / 5);

    RecordProperty("save_us", static_cast<int>(save_us));
    std::mt19937 rng(12345);
    int last = 0, advanced = 0;
    for (int round = 0; round < 200; ++round) {
        int ready[2];
        ASSERT_EQ(::pipe(ready), 0);
        const pid_t child = ::fork();
        ASSERT_GE(child, 0) << std::strerror(errno);
        if (child == 0) {
            // One whole save first (so its page faults are behind it), then say which, then
            // keep saving until killed.
            ::close(ready[0]);
            auto now = parse_goal(read_text(path), path);
            int n = now.ok() ? std::stoi(now->name.substr(2)) : 1000000;
            if (!write_goal_file(path, goal_for(++n)).ok()) ::_exit(3);
            if (::write(ready[1], &n, sizeof n) != static_cast<ssize_t>(sizeof n)) ::_exit(4);
            for (int i = 0; i < 100000; ++i)
                if (!write_goal_file(path, goal_for(++n)).ok()) ::_exit(3);
            ::_exit(0);
        }
        ::close(ready[1]);
        int first_saved = -1;
        ASSERT_EQ(::read(ready[0], &first_saved, sizeof first_saved), static_cast<ssize_t>(sizeof first_saved));
        ::close(ready[0]);
        std::this_thread::sleep_for(std::chrono::microseconds(rng() % static_cast<unsigned>(3 * save_us)));
        ::kill(child, SIGKILL);
        int status = 0;
        ASSERT_EQ(::waitpid(child, &status, 0), child);
        ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child ended on its own: status " << status;
        auto g = read_goal_file(path, c.camera, c.target);
        ASSERT_TRUE(g.ok()) << "round " << round << ": " << g.message();
        const int n = std::stoi(g->name.substr(2));
        ASSERT_GE(n, first_saved) << "round " << round << ": a finished save must stay";
        ASSERT_GT(n, last) << "round " << round;
        ASSERT_EQ(g->T_camera_target.matrix(), goal_for(n).T_camera_target.matrix()) << "round " << round;
        advanced += n > first_saved;
        last = n;
    }
    RecordProperty("rounds_with_later_saves", advanced);
    if (on_shm) std::filesystem::remove_all(shm_template);
}

// ---------------------------------------------------------------- state file

TEST(StateFile, RoundTripsAndRefusesNonsense) {
    OperatorState s = initial_operator_state(default_config());
    s.aid.wireframe = false;
    s.aid.translation_text = false;
    s.threshold_offset = -6;
    s.min_contrast = 40;
    s.tracking = false;
    OperatorState back = initial_operator_state(default_config());
    ASSERT_TRUE(parse_state(state_to_toml(s), "state.toml", back).ok());
    EXPECT_EQ(state_to_toml(back), state_to_toml(s));
    EXPECT_FALSE(back.aid.wireframe);
    EXPECT_EQ(back.threshold_offset, -6);
    EXPECT_FALSE(back.tracking);

    OperatorState untouched = initial_operator_state(default_config());
    const std::string before = state_to_toml(untouched);
    auto r = parse_state("[aid]\ncrosshairs = false\n[threshold]\nmin_contrast = 900\n", "state.toml", untouched);
    EXPECT_TRUE(contains(r.message(), "state.toml:4: key 'threshold.min_contrast': expected an integer in 1..255"))
        << r.message();
    EXPECT_EQ(state_to_toml(untouched), before) << "nothing applied from a refused file";
    r = parse_state("[aid]\ncrosshair = false\n", "state.toml", untouched);
    EXPECT_TRUE(contains(r.message(), "state.toml:2: key 'aid.crosshair': unknown key")) << r.message();
    r = parse_state("[aid\n", "state.toml", untouched);
    EXPECT_TRUE(contains(r.message(), "state.toml:1: not a valid state file")) << r.message();
}

// ---------------------------------------------------------------- commands

Config config_in(const TempDir& dir) {
    Config c = default_config();
    c.goal.file = dir.file("goal.toml");
    c.goal.state_file = dir.file("state.toml");
    c.goal.directory = dir.file("goals");
    return c;
}

TEST(CommandHandler, EachToggleFlipsItsElementAndNothingElse) {
    const Config c = default_config();
    const CommandHandler h = command_handler(c);
    struct Case {
        Command command;
        bool AidParams::*field;
    };
    const Case cases[] = {{Command::kToggleCrosshairs, &AidParams::crosshairs},
                          {Command::kToggleWireframe, &AidParams::wireframe},
                          {Command::kToggleOrientationReticle, &AidParams::orientation_reticle},
                          {Command::kToggleOrientationText, &AidParams::orientation_text},
                          {Command::kToggleTranslationReticle, &AidParams::translation_reticle},
                          {Command::kToggleTranslationText, &AidParams::translation_text}};
    for (const Case& k : cases) {
        OperatorState s = initial_operator_state(c);
        const std::string before = state_to_toml(s);
        const CommandOutcome o = h.apply(s, k.command, std::nullopt, 0);
        EXPECT_EQ(o.changed, kChangedAid) << to_string(k.command);
        EXPECT_TRUE(o.state_to_save);
        EXPECT_FALSE(o.refused);
        EXPECT_EQ(s.aid.*k.field, !(c.aid.*k.field)) << to_string(k.command);
        EXPECT_TRUE(contains(o.message, " off")) << o.message;
        int differing = 0;
        for (const Case& other : cases) differing += (s.aid.*other.field) != (c.aid.*other.field);
        EXPECT_EQ(differing, 1) << to_string(k.command);
        h.apply(s, k.command, std::nullopt, 0);
        EXPECT_EQ(state_to_toml(s), before) << "twice is back";
    }
}

TEST(CommandHandler, TrackingContrastAndGoalCommands) {
    Config c = default_config();
    c.input.threshold_offset_step = 5;
    const CommandHandler h = command_handler(c);
    OperatorState s = initial_operator_state(c);

    auto o = h.apply(s, Command::kToggleTracking, std::nullopt, 0);
    EXPECT_EQ(o.changed, kChangedTracking);
    EXPECT_FALSE(s.tracking);

    o = h.apply(s, Command::kContrastUp, std::nullopt, 0);
    EXPECT_EQ(o.changed, kChangedThreshold);
    EXPECT_EQ(s.threshold_offset, 5);
    h.apply(s, Command::kContrastDown, std::nullopt, 0);
    h.apply(s, Command::kContrastDown, std::nullopt, 0);
    EXPECT_EQ(s.threshold_offset, -5);
    h.apply(s, Command::kMinContrastUp, std::nullopt, 0);
    EXPECT_EQ(s.min_contrast, 28);
    h.apply(s, Command::kMinContrastDown, std::nullopt, 0);
    h.apply(s, Command::kMinContrastDown, std::nullopt, 0);
    EXPECT_EQ(s.min_contrast, 20);
    for (int i = 0; i < 10; ++i) h.apply(s, Command::kMinContrastDown, std::nullopt, 0);
    EXPECT_EQ(s.min_contrast, 1) << "clamped to the config's range";
    o = h.apply(s, Command::kMinContrastDown, std::nullopt, 0);
    EXPECT_TRUE(o.refused);
    EXPECT_EQ(o.changed, 0u);
    ThresholdParams tp;
    s.apply_to(tp);
    EXPECT_EQ(tp.min_contrast, 1);
    EXPECT_EQ(tp.threshold_offset, -5);

    o = h.apply(s, Command::kSetGoalToCurrent, std::nullopt, 0);
    EXPECT_TRUE(o.refused) << "no pose, no goal";
    EXPECT_FALSE(s.goal.has_value());
    o = h.apply(s, Command::kSaveGoal, std::nullopt, 0);
    EXPECT_TRUE(o.refused);
    EXPECT_EQ(o.io, CommandOutcome::Io::kNone);
    o = h.apply(s, Command::kSetGoalToCurrent, some_pose(2), 1714566896);
    EXPECT_EQ(o.changed, kChangedGoal);
    ASSERT_TRUE(s.goal.has_value());
    EXPECT_EQ(s.goal->T_camera_target.matrix(), some_pose(2).matrix());
    EXPECT_EQ(s.goal->time, "2024-05-01T12:34:56Z");
    EXPECT_EQ(h.apply(s, Command::kSaveGoal, std::nullopt, 0).io, CommandOutcome::Io::kSaveGoal);
    EXPECT_EQ(h.apply(s, Command::kLoadGoal, std::nullopt, 0).io, CommandOutcome::Io::kLoadGoal);
    EXPECT_EQ(h.apply(s, Command::kNextGoal, std::nullopt, 0).io, CommandOutcome::Io::kNextGoal);
    EXPECT_EQ(h.apply(s, Command::kSnapshot, std::nullopt, 0).io, CommandOutcome::Io::kSnapshot);
    o = h.apply(s, Command::kSetGoalToObject, some_pose(3), 0);
    EXPECT_EQ(o.changed, kChangedGoal);
    EXPECT_EQ(s.goal->T_camera_target.matrix(), Eigen::Matrix4d::Identity());
    o = h.apply(s, Command::kClearGoal, std::nullopt, 0);
    EXPECT_EQ(o.changed, kChangedGoal);
    EXPECT_FALSE(s.goal.has_value());
    EXPECT_TRUE(h.apply(s, Command::kClearGoal, std::nullopt, 0).refused);
}

// The panel as the service runs it: the vision thread applies the command (CommandHandler, and
// housekeeping_request() as VisionStage::apply does), the housekeeping thread does its file work
// (Housekeeper), and a goal it loads goes back to the vision thread's state.
struct Panel {
    explicit Panel(const Config& c)
        : handler(command_handler(c)), housekeeper(goal_store(c)), state(initial_operator_state(c)) {}
    HousekeepingDone press(Command command, const std::optional<Transform>& pose = std::nullopt, std::time_t when = 0) {
        const CommandOutcome o = handler.apply(state, command, pose, when);
        HousekeepingDone done = housekeeper.handle(housekeeping_request(o, state), true, true);
        if (done.loaded) state.goal = done.loaded;
        return done;
    }
    void start() { state = housekeeper.load_at_start(state); }
    CommandHandler handler;
    Housekeeper housekeeper;
    OperatorState state;
};

TEST(Housekeeper, SettingsAndTheSavedGoalSurviveARestart) {
    TempDir dir;
    const Config c = config_in(dir);
    {
        test::LogCapture log;
        Panel first(c);
        first.start();
        EXPECT_FALSE(contains(log.text(), "[warning]")) << "first start: no files yet, no complaints\n" << log.text();
        EXPECT_TRUE(contains(log.text(), "goal: none saved yet")) << log.text();
        first.press(Command::kToggleWireframe);
        first.press(Command::kContrastUp);
        first.press(Command::kToggleTracking);
        first.press(Command::kSetGoalToCurrent, some_pose(4), 1714566896);
        ASSERT_TRUE(first.state.goal.has_value());
        const HousekeepingDone saved = first.press(Command::kSaveGoal);
        EXPECT_TRUE(saved.saved) << log.text();
        EXPECT_TRUE(contains(log.text(), "goal: 'goal-20240501-123456' saved to " + c.goal.file)) << log.text();
        EXPECT_TRUE(std::filesystem::exists(c.goal.file));
        EXPECT_TRUE(std::filesystem::exists(c.goal.directory + "/goal-20240501-123456.toml"));
        // Set a different goal without saving: a restart goes back to the saved one.
        first.press(Command::kSetGoalToCurrent, some_pose(5), 1714566999);
    }
    test::LogCapture log;
    Panel second(c);
    second.start();
    EXPECT_FALSE(contains(log.text(), "[warning]")) << log.text();
    const OperatorState& s = second.state;
    EXPECT_FALSE(s.aid.wireframe);
    EXPECT_TRUE(s.aid.crosshairs);
    EXPECT_EQ(s.threshold_offset, c.detector.threshold.threshold_offset + c.input.threshold_offset_step);
    EXPECT_FALSE(s.tracking);
    ASSERT_TRUE(s.goal.has_value());
    EXPECT_EQ(s.goal->name, "goal-20240501-123456");
    EXPECT_EQ(s.goal->T_camera_target.matrix(), some_pose(4).matrix());
}

TEST(Housekeeper, LoadGoalRereadsTheFileAndARefusedFileKeepsThePreviousGoal) {
    TempDir dir;
    const Config c = config_in(dir);
    test::LogCapture log;
    Panel panel(c);
    panel.start();
    panel.press(Command::kSetGoalToCurrent, some_pose(6), 1714566896);
    ASSERT_TRUE(panel.press(Command::kSaveGoal).saved);
    panel.press(Command::kSetGoalToObject);
    HousekeepingDone done = panel.press(Command::kLoadGoal);
    ASSERT_TRUE(done.loaded.has_value()) << log.text();
    EXPECT_EQ(panel.state.goal->T_camera_target.matrix(), some_pose(6).matrix());

    // Damaged on disk by someone else: refused, the goal in use stays.
    const std::string good = read_text(c.goal.file);
    write_text(c.goal.file, good.substr(0, good.size() / 3));
    log.clear();
    done = panel.press(Command::kLoadGoal);
    EXPECT_FALSE(done.loaded.has_value());
    EXPECT_TRUE(done.saved) << "a refused load is no failed save";
    EXPECT_TRUE(contains(log.text(), "[error] goal: " + c.goal.file + ":")) << log.text();
    EXPECT_TRUE(contains(log.text(), "(the previous goal stays)")) << log.text();
    EXPECT_EQ(panel.state.goal->T_camera_target.matrix(), some_pose(6).matrix());

    // Taken with another camera: refused with what differs.
    Goal other = some_goal(7);
    other.camera.cx = 300.0;
    ASSERT_TRUE(write_goal_file(c.goal.file, other).ok());
    log.clear();
    done = panel.press(Command::kLoadGoal);
    EXPECT_FALSE(done.loaded.has_value());
    EXPECT_TRUE(contains(log.text(), "camera.cx = 300 in the goal, 319.5 in the config")) << log.text();
    EXPECT_EQ(panel.state.goal->T_camera_target.matrix(), some_pose(6).matrix());

    // Once the pipeline has stopped a load is not done (nothing would take the goal).
    log.clear();
    const CommandOutcome o = panel.handler.apply(panel.state, Command::kLoadGoal, std::nullopt, 0);
    done = panel.housekeeper.handle(housekeeping_request(o, panel.state), true, false);
    EXPECT_FALSE(done.loaded.has_value());
    EXPECT_TRUE(contains(log.text(), "goal: stopping, not loaded")) << log.text();

    // At start, a refused goal file is a warning and no goal.
    log.clear();
    Panel restarted(c);
    restarted.start();
    EXPECT_TRUE(contains(log.text(), "[warning] goal: ")) << log.text();
    EXPECT_TRUE(contains(log.text(), "camera.cx = 300")) << log.text();
    EXPECT_FALSE(restarted.state.goal.has_value());
}

TEST(Housekeeper, NextGoalCyclesTheStoredGoalsSkippingBadOnes) {
    TempDir dir;
    const Config c = config_in(dir);
    std::filesystem::create_directory(c.goal.directory);
    for (int k = 1; k <= 3; ++k) {
        Goal g = some_goal(k);
        g.name = "stored-" + std::to_string(k);
        ASSERT_TRUE(write_goal_file(c.goal.directory + "/" + g.name + ".toml", g).ok());
    }
    write_text(c.goal.directory + "/stored-2b.toml", "not a goal");
    write_text(c.goal.directory + "/.stored-0.toml.tmp", "a temporary");
    write_text(c.goal.directory + "/notes.txt", "not a goal either");
    test::LogCapture log;
    Panel panel(c);
    panel.start();
    std::vector<std::string> seen;
    for (int i = 0; i < 4; ++i) {
        const HousekeepingDone done = panel.press(Command::kNextGoal);
        ASSERT_TRUE(done.loaded.has_value()) << log.text();
        seen.push_back(panel.state.goal->name);
    }
    EXPECT_EQ(seen, (std::vector<std::string>{"stored-1", "stored-2", "stored-3", "stored-1"}));
    EXPECT_TRUE(contains(log.text(), "[warning] goal: skipped ")) << log.text();
    EXPECT_TRUE(contains(log.text(), "stored-2b.toml")) << log.text();
    std::vector<std::string> skipped;
    auto g = panel.housekeeper.store().next_goal("stored-2", &skipped);
    ASSERT_TRUE(g.ok());
    EXPECT_EQ(g->name, "stored-3");
    ASSERT_EQ(skipped.size(), 1u);
    EXPECT_TRUE(contains(skipped[0], "stored-2b.toml")) << skipped[0];

    Config no_dir = c;
    no_dir.goal.directory.clear();
    Panel without(no_dir);
    log.clear();
    const HousekeepingDone done = without.press(Command::kNextGoal);
    EXPECT_FALSE(done.loaded.has_value());
    EXPECT_TRUE(contains(log.text(), "no [goal] directory configured")) << log.text();
}

TEST(Housekeeper, ACorruptStateFileKeepsTheConfigsSettings) {
    TempDir dir;
    const Config c = config_in(dir);
    write_text(c.goal.state_file, "[aid]\ncrosshairs = \"maybe\"\n");
    test::LogCapture log;
    Panel panel(c);
    panel.start();
    EXPECT_TRUE(contains(log.text(), "state.toml:2: key 'aid.crosshairs': expected true or false")) << log.text();
    EXPECT_TRUE(contains(log.text(), "(the config's settings are used)")) << log.text();
    EXPECT_TRUE(panel.state.aid.crosshairs);
    // The next change writes a good file again.
    EXPECT_TRUE(panel.press(Command::kToggleCrosshairs).saved);
    OperatorState back = initial_operator_state(c);
    ASSERT_TRUE(parse_state(read_text(c.goal.state_file), "state.toml", back).ok());
    EXPECT_FALSE(back.aid.crosshairs);
}

TEST(Housekeeper, SavingWithoutAGoalFileIsRefusedNotLost) {
    Config c = default_config();
    c.goal = GoalParams{};
    test::LogCapture log;
    Panel panel(c);
    panel.press(Command::kSetGoalToCurrent, some_pose(1), 0);
    const HousekeepingDone done = panel.press(Command::kSaveGoal);
    EXPECT_TRUE(done.saved) << "nowhere configured is the config's choice, not a failed save";
    EXPECT_TRUE(contains(log.text(), "[warning] goal: no [goal] file or directory configured")) << log.text();
    EXPECT_TRUE(contains(log.text(), "not saved")) << log.text();
    EXPECT_TRUE(panel.state.goal.has_value()) << "the goal in use stays";
}

TEST(Housekeeper, AFailedSaveIsReportedAndTheFinalStateIsWritten) {
    TempDir dir;
    Config c = config_in(dir);
    c.goal.file = dir.file("no-such-dir/goal.toml");
    c.goal.directory.clear();
    test::LogCapture log;
    Panel panel(c);
    panel.press(Command::kSetGoalToObject);
    EXPECT_FALSE(panel.press(Command::kSaveGoal).saved);
    EXPECT_TRUE(contains(log.text(), "[error] goal: " + dir.file("no-such-dir/"))) << log.text();
    panel.state.aid.crosshairs = false;
    EXPECT_TRUE(panel.housekeeper.save_final(panel.state));
    OperatorState back = initial_operator_state(c);
    ASSERT_TRUE(parse_state(read_text(c.goal.state_file), "state.toml", back).ok());
    EXPECT_FALSE(back.aid.crosshairs);
    Config unwritable = c;
    unwritable.goal.state_file = dir.file("no-such-dir/state.toml");
    EXPECT_FALSE(Housekeeper(goal_store(unwritable)).save_final(panel.state));
}

TEST(Housekeeper, ABatchWritesEachFileOnceWithTheNewestContent) {
    using K = HousekeepingRequest::Kind;
    auto request = [](K kind, const char* goal) {
        HousekeepingRequest r;
        r.kind = kind;
        if (goal) {
            r.state.goal = some_goal(1);
            r.state.goal->name = goal;
        }
        return r;
    };
    const std::vector<HousekeepingRequest> batch = {request(K::kSaveState, nullptr), request(K::kSaveGoal, "a"),
                                                    request(K::kSaveGoal, "b"),      request(K::kSaveState, nullptr),
                                                    request(K::kSaveGoal, "a"),      request(K::kLog, nullptr)};
    std::vector<bool> skipped;
    for (std::size_t i = 0; i < batch.size(); ++i) skipped.push_back(superseded(batch, i));
    EXPECT_EQ(skipped, (std::vector<bool>{true, true, false, false, false, false}));
}

}  // namespace
}  // namespace teleaid
