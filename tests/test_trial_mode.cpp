// Trial mode (paper §6.3, issue 12 part 2): trial_start / trial_done on the vision thread, the
// final pose error averaged over the last 0.5 s against the synthetic camera's truth, the aid
// hidden on trials without it, and `teleaid replay --buttons` writing the results CSV.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/json_value.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/geometry/pose_error.hpp"
#include "teleaid/pipeline/trial_recorder.hpp"
#include "teleaid/pipeline/vision_stage.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/trials/trials.hpp"

namespace teleaid {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kFps = 30.0;
constexpr std::int64_t kPeriodNs = 33'333'333;  // period_ns_of(30)

std::int64_t ms(std::int64_t v) { return v * 1'000'000; }

// The mean of the truth's pose errors over frames [first, last], as the recorder averages them:
// translations summed, rotations as sign-aligned quaternions.
struct TruthMean {
    double position_cm = 0.0;
    double orientation_deg = 0.0;
    Eigen::Vector3d translation_cm = Eigen::Vector3d::Zero();
};
TruthMean truth_mean(const std::vector<Transform>& truth_poses, const Transform& goal, const Config& config) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector4d q_sum = Eigen::Vector4d::Zero(), q_first = Eigen::Vector4d::Zero();
    for (std::size_t i = 0; i < truth_poses.size(); ++i) {
        const PoseError e = compute_pose_error(truth_poses[i], goal, config.T_tool_camera, config.pose_error_mode);
        sum += e.T_tool_goaltool.translation();
        Eigen::Vector4d q = Eigen::Quaterniond(e.T_tool_goaltool.linear()).coeffs();
        if (i == 0)
            q_first = q;
        else if (q.dot(q_first) < 0)
            q = -q;
        q_sum += q;
    }
    const double n = static_cast<double>(truth_poses.size());
    TruthMean m;
    m.translation_cm = sum / n / 10.0;
    m.position_cm = m.translation_cm.norm();
    m.orientation_deg =
        kRadToDeg * Eigen::AngleAxisd(Eigen::Quaterniond(Eigen::Vector4d(q_sum / n)).normalized()).angle();
    return m;
}

std::vector<ScheduledTrial> two_trials() { return {ScheduledTrial{1, 1, 6, true}, ScheduledTrial{1, 2, 4, false}}; }

// The vision stage on the synthetic approach, frame by frame, with the presses given up front
// (as a replay's script gives them): the recorder applies each at its own time.
TEST(TrialRecorder, ScriptedSessionMeasuresTheFinalErrorAgainstTheSyntheticTruth) {
    const Config config = default_config();
    TrajectoryOptions topt;
    topt.supersample = 3;  // enough for tracking, quicker than the default
    const Trajectory trajectory(TrajectoryKind::approach, config.camera, config.target, topt);
    SyntheticRenderer renderer(config.camera, config.target);
    VisionStage vision(vision_stage_params(config));
    Goal goal = make_goal(Trajectory::goal_pose(), config.camera, config.target, 0);
    vision.set_goal(goal);
    TrialRecorderParams rp;
    rp.schedule = two_trials();
    rp.clock = TrialRecorderParams::Clock::kRecording;
    rp.frame_period_ns = kPeriodNs;
    TrialRecorder recorder(rp);
    vision.set_trial_recorder(&recorder);
    // Trial 1 (aid shown) from 0.5 s to 2.5 s, in the middle of the approach; a stray "done"
    // before any start; trial 2 (aid hidden) from 4.2 s to 5.5 s, holding near the goal.
    for (const auto& [c, t] : {std::pair{Command::kTrialDone, ms(100)},
                               {Command::kTrialStart, ms(500)},
                               {Command::kTrialDone, ms(2500)},
                               {Command::kTrialStart, ms(4200)},
                               {Command::kTrialDone, ms(5500)}})
        EXPECT_FALSE(vision.apply(CommandEvent{c, t}).has_value()) << "trial commands go to the recorder";

    Image image(config.camera.width, config.camera.height);
    std::vector<Transform> truth;
    std::vector<bool> hidden;
    const int frames = 180;  // 6 s
    for (int k = 0; k < frames; ++k) {
        const SceneParams scene = trajectory.scene(k, kFps);
        renderer.render(scene, image.mutable_view());
        truth.push_back(scene.T_camera_target);
        CapturedFrame f;
        f.luma = image.view();
        f.sequence = static_cast<std::uint64_t>(k);
        f.times.capture_ns = 1'000'000'000 + k * kPeriodNs;
        AidFrame aid;
        vision.process(f, aid);
        ASSERT_TRUE(aid.track.found) << "frame " << k;
        hidden.push_back(aid.video_only);
    }
    recorder.finish();

    std::vector<TrialEvent> events;
    TrialEvent e;
    while (recorder.poll(e)) events.push_back(e);
    ASSERT_EQ(events.size(), 5u);
    EXPECT_EQ(events[0].kind, TrialEvent::Kind::kRefused) << events[0].message;
    EXPECT_EQ(events[1].kind, TrialEvent::Kind::kStarted);
    ASSERT_EQ(events[2].kind, TrialEvent::Kind::kRecorded) << events[2].message;
    EXPECT_EQ(events[3].kind, TrialEvent::Kind::kStarted);
    ASSERT_EQ(events[4].kind, TrialEvent::Kind::kRecorded) << events[4].message;
    EXPECT_EQ(recorder.next_index(), 2u);

    // The window (done − 0.5 s, done]: frames 61..75 for 2.5 s, 151..165 for 5.5 s (k × 33.33 ms).
    struct Expect {
        int first, last;
        double time_s;
        const TrialEvent& event;
    };
    for (const Expect& x : {Expect{61, 75, 2.0, events[2]}, Expect{151, 165, 1.3, events[4]}}) {
        const RecordedTrial& r = x.event.trial;
        SCOPED_TRACE(x.event.message);
        EXPECT_NEAR(r.result.time_s, x.time_s, 1e-9);
        EXPECT_EQ(r.frames_averaged, x.last - x.first + 1);
        const TruthMean m =
            truth_mean({truth.begin() + x.first, truth.begin() + x.last + 1}, goal.T_camera_target, config);
        // The detector's accuracy on a moving, blurred target 0.5..0.9 m away (README "Measured":
        // p95 0.67 mm, 0.14°), against errors of up to 24 cm and 15° here.
        EXPECT_NEAR(r.result.position_error_cm, m.position_cm, 0.05);
        EXPECT_NEAR(r.result.orientation_error_deg, m.orientation_deg, 0.1);
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.translation_cm[i], m.translation_cm[i], 0.05) << "axis " << i;
    }
    // The approach still moves at 2.5 s: the first trial's error is large, the second's is not.
    EXPECT_GT(events[2].trial.result.position_error_cm, 1.0);
    EXPECT_LT(events[4].trial.result.position_error_cm, 0.2);
    EXPECT_EQ(events[2].trial.result.start_location, 6);
    EXPECT_TRUE(events[2].trial.result.aid);
    EXPECT_FALSE(events[4].trial.result.aid);

    // The aid is hidden exactly while the trial without it runs: from the first frame at or after
    // 4.2 s (frame 127, 4.2333 s) to the last before 5.5 s (frame 165, 5.49999994 s).
    for (int k = 0; k < frames; ++k) EXPECT_EQ(hidden[k], k >= 127 && k <= 165) << "frame " << k;
}

TEST(TrialRecorder, NoPoseBeforeDoneIsNotRecordedAndTheTrialRunsAgain) {
    TrialRecorderParams rp;
    rp.schedule = two_trials();
    TrialRecorder recorder(rp);
    AidFrame lost;  // has_error = false: the target was not tracked
    CapturedFrame f;
    recorder.command({Command::kTrialStart, ms(10)});
    recorder.command({Command::kTrialDone, ms(900)});
    for (int k = 0; k < 40; ++k) {
        f.times.capture_ns = ms(25 * k);
        recorder.observe(f, lost);
    }
    TrialEvent e;
    ASSERT_TRUE(recorder.poll(e));
    EXPECT_EQ(e.kind, TrialEvent::Kind::kStarted);
    ASSERT_TRUE(recorder.poll(e));
    EXPECT_EQ(e.kind, TrialEvent::Kind::kRefused);
    EXPECT_NE(e.message.find("no pose error measured"), std::string::npos) << e.message;
    EXPECT_EQ(recorder.next_index(), 0u) << "the same trial is next";
    EXPECT_FALSE(recorder.running());
}

// A press that reaches the vision thread late (live: frames already processed) still averages the
// frames before it, and "done" waits for the frame that comes after it (or the end).
TEST(TrialRecorder, ALatePressAveragesTheFramesBeforeItsTimeStamp) {
    TrialRecorderParams rp;
    rp.schedule = two_trials();
    TrialRecorder recorder(rp);
    CapturedFrame f;
    AidFrame aid;
    aid.has_error = true;
    auto frame = [&](int k, double x_mm) {
        f.times.capture_ns = ms(100 * k);
        aid.error.T_tool_goaltool = Transform(Eigen::Translation3d(x_mm, 0, 0));
        recorder.observe(f, aid);
    };
    recorder.command({Command::kTrialStart, ms(0)});
    for (int k = 0; k <= 20; ++k) frame(k, k <= 15 ? 10.0 : 40.0);  // 10 mm up to 1.5 s, then 40 mm
    recorder.command({Command::kTrialDone, ms(1500)});              // pressed at 1.5 s, arriving at 2.0 s
    TrialEvent e;
    ASSERT_TRUE(recorder.poll(e));
    EXPECT_FALSE(recorder.poll(e)) << "not applied before a frame after it";
    frame(21, 40.0);
    ASSERT_TRUE(recorder.poll(e));
    ASSERT_EQ(e.kind, TrialEvent::Kind::kRecorded) << e.message;
    EXPECT_EQ(e.trial.frames_averaged, 5) << "1.1 .. 1.5 s";
    EXPECT_NEAR(e.trial.result.position_error_cm, 1.0, 1e-12);
    EXPECT_NEAR(e.trial.result.time_s, 1.5, 1e-12);
}

TEST(TrialRecorder, CsvLineHasTheReportsColumnsFirst) {
    RecordedTrial t;
    t.result = TrialResult{2, 7, 3, false, 12.5, 0.25, 1.5};
    t.translation_cm = Eigen::Vector3d(0.15, -0.2, 0.0);
    t.rotation_deg = PitchYawRoll{1.0, -1.0, 0.5};
    t.frames_averaged = 15;
    const std::string text = std::string(kTrialCsvHeader) + "," + std::string(kTrialCsvExtraHeader) + "\n" +
                             recorded_trial_csv_line(t) + "\n";
    auto parsed = parse_trial_csv(text, "t.csv");
    ASSERT_TRUE(parsed.ok()) << parsed.message();
    ASSERT_EQ(parsed->size(), 1u);
    EXPECT_EQ((*parsed)[0].trial, 7);
    EXPECT_FALSE((*parsed)[0].aid);
    EXPECT_DOUBLE_EQ((*parsed)[0].time_s, 12.5);
    EXPECT_DOUBLE_EQ((*parsed)[0].position_error_cm, 0.25);
    EXPECT_NE(text.find(",0.1500,-0.2000,0.0000,1.0000,-1.0000,0.5000,15\n"), std::string::npos) << text;
}

// Aid hidden: the screen is the video alone. Every pixel of the area above the text region is
// the camera pixel's grey (inside the picture) or black (outside), and no error text is shown.
TEST(TrialMode, AidHiddenDrawsNoOverlay) {
    const Config config = default_config();
    Image image(config.camera.width, config.camera.height);
    SceneParams scene;
    scene.T_camera_target = Trajectory::goal_pose();
    SyntheticRenderer(config.camera, config.target).render(scene, image.mutable_view());
    VisionStage vision(vision_stage_params(config));
    Goal goal = make_goal(Trajectory::goal_pose(), config.camera, config.target, 0);
    goal.T_camera_target.translation().x() += 30.0;  // a visible error: reticles off centre
    vision.set_goal(goal);
    CapturedFrame f;
    f.luma = image.view();
    AidFrame aid;
    vision.process(f, aid);
    ASSERT_TRUE(aid.has_error);

    DisplayParams dp = config.display;
    const int w = 1280, h = 1024;
    std::vector<std::uint32_t> pixels(static_cast<std::size_t>(w) * h);
    PixelView screen;
    screen.data = reinterpret_cast<std::uint8_t*>(pixels.data());
    screen.width = w;
    screen.height = h;
    screen.line_length = w * 4;
    screen.format = PixelFormat{};
    auto count_differences = [&](bool video_only) {
        Compositor compositor(dp, config.camera, config.target);
        aid.video_only = video_only;
        compositor.draw(image.view(), aid, screen);
        const OverlayLayout& l = compositor.layout();
        const GreyConverter grey(screen.format);
        int differ = 0;
        for (int y = l.aid_area.y; y < l.aid_area.bottom(); ++y)
            for (int x = 0; x < w; ++x) {
                const bool in_video = x >= l.video.x && x < l.video.right() && y >= l.video.y && y < l.video.bottom();
                const std::uint32_t want =
                    in_video ? grey.lut(image.view().at((x - l.video.x) / l.scale, (y - l.video.y) / l.scale))
                             : grey.lut(0);
                differ += pixels[static_cast<std::size_t>(y) * w + x] != want;
            }
        return differ;
    };
    EXPECT_GT(count_differences(false), 1000) << "with the aid, its elements cover pixels";
    EXPECT_EQ(count_differences(true), 0) << "without it, the video only";
}

// ---------------------------------------------------------------- the command line

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct TrialCli : ::testing::Test {
    std::string dir;
    void SetUp() override {
        char tmpl[] = "/tmp/teleaid-trial-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir = tmpl;
    }
    void TearDown() override { std::filesystem::remove_all(dir); }
    std::string path(const std::string& name) const { return dir + "/" + name; }
    int run(const std::string& args) const {
        const std::string cmd =
            std::string(TELEAID_BINARY) + " " + args + " >" + path("out.txt") + " 2>" + path("err.txt");
        const int status = std::system(cmd.c_str());
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    std::string err() const { return read_text(path("err.txt")); }
};

// The whole protocol through `teleaid replay`: a schedule, scripted presses, the synthetic camera
// approaching the goal; the CSV rows' time and final error checked against the synthetic truth in
// the replay's own log.
TEST_F(TrialCli, ReplayWithScriptedPressesWritesTheTrialRows) {
    const Config config = default_config();
    ASSERT_EQ(run("trials schedule --subjects 1 --locations 1 --seed 3 --out " + path("schedule.toml")), 0) << err();
    auto schedule = read_trial_schedule(read_text(path("schedule.toml")), "schedule.toml");
    ASSERT_TRUE(schedule.ok()) << schedule.message();
    ASSERT_EQ(schedule->size(), 2u);
    // The default config at 30 fps, its last section [trials] replaced by ours.
    std::string text = read_text(std::string(TELEAID_SOURCE_DIR) + "/firmware-config/teleaid.toml");
    const auto fps = text.find("\nfps = 60\n");
    const auto at = text.find("\n[trials]");
    ASSERT_NE(fps, std::string::npos);
    ASSERT_NE(at, std::string::npos);
    text = text.substr(0, at) + "\n[trials]\nschedule = \"" + path("schedule.toml") + "\"\nsubject = 1\nresults = \"" +
           path("results/trials.csv") + "\"\n";
    text.replace(fps, 10, "\nfps = 30\n");
    std::filesystem::create_directories(path("results"));
    std::ofstream(path("config.toml")) << text;
    std::ofstream(path("buttons.txt")) << "# trial 1 during the approach, trial 2 at the goal\n"
                                          "500 command trial_start\n2500 command trial_done\n"
                                          "4200 command trial_start\n5500 command trial_done\n";
    ASSERT_EQ(run("replay --config " + path("config.toml") + " --log " + path("log.jsonl") +
                  " --source synthetic --trajectory approach --frames 180 --fast --goal-to-approach --buttons " +
                  path("buttons.txt")),
              0)
        << err();
    EXPECT_NE(err().find("2 trials recorded"), std::string::npos) << err();

    // The truth of every frame, from the log.
    std::vector<Transform> truth(180);
    std::istringstream log(read_text(path("log.jsonl")));
    std::string line;
    int lines = 0;
    while (std::getline(log, line)) {
        const auto j = test::parse_json(line);
        ASSERT_TRUE(j.has_value()) << line;
        const auto seq = static_cast<std::size_t>((*j)["sequence"].number);
        const test::JsonValue& m = (*j)["truth_T_camera_target"];
        ASSERT_LT(seq, truth.size());
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) truth[seq].matrix()(r, c) = m.array[r].array[c].number;
        ++lines;
    }
    ASSERT_EQ(lines, 180);

    const std::string csv = read_text(path("results/trials.csv"));
    auto rows = parse_trial_csv(csv, "trials.csv");
    ASSERT_TRUE(rows.ok()) << rows.message() << "\n" << csv;
    ASSERT_EQ(rows->size(), 2u) << csv;
    EXPECT_EQ(csv.substr(0, csv.find('\n')), std::string(kTrialCsvHeader) + "," + std::string(kTrialCsvExtraHeader));
    const double times[] = {2.0, 1.3};
    const int firsts[] = {61, 151};
    for (int i = 0; i < 2; ++i) {
        const TrialResult& r = (*rows)[static_cast<std::size_t>(i)];
        SCOPED_TRACE("trial " + std::to_string(r.trial));
        EXPECT_EQ(r.trial, (*schedule)[static_cast<std::size_t>(i)].trial);
        EXPECT_EQ(r.aid, (*schedule)[static_cast<std::size_t>(i)].aid);
        EXPECT_EQ(r.start_location, 1);
        EXPECT_NEAR(r.time_s, times[i], 1e-9);
        const TruthMean m =
            truth_mean({truth.begin() + firsts[i], truth.begin() + firsts[i] + 15}, Trajectory::goal_pose(), config);
        EXPECT_NEAR(r.position_error_cm, m.position_cm, 0.05);
        EXPECT_NEAR(r.orientation_error_deg, m.orientation_deg, 0.1);
    }

    // A second replay resumes after the recorded trials: nothing left to run, nothing appended.
    ASSERT_EQ(run("replay --config " + path("config.toml") + " --log " + path("log2.jsonl") +
                  " --source synthetic --trajectory approach --frames 60 --fast --goal-to-approach --buttons " +
                  path("buttons.txt")),
              0)
        << err();
    EXPECT_NE(err().find("all 2 scheduled trials are recorded"), std::string::npos) << err();
    EXPECT_EQ(read_text(path("results/trials.csv")), csv);
}

}  // namespace
}  // namespace teleaid
