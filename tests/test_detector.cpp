// The whole detection against ground truth: the synthetic camera's, and the independent
// renderer's frames in the eval-sample, TELEAID_SHARED_DIR (axes, pixel centres, point order).
#include <gtest/gtest.h>

#include "support/allocation_counter.hpp"
#include "support/test_config.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <new>
#include <numbers>
#include <string>
#include <vector>

#include "teleaid/config/config.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Transform pose(double x, double y, double z, double pitch_deg, double yaw_deg, double roll_deg) {
    return make_transform(rotation_from_pitch_yaw_roll({pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg}),
                          Eigen::Vector3d(x, y, z));
}

double max_point_error(const Detection& d, const RenderTruth& t) {
    double e = 0.0;
    for (int i = 0; i < kTargetPoints; ++i) e = std::max(e, (d.points_px[i] - t.points_px[i]).norm());
    return e;
}

struct Fixture : ::testing::Test {
    Config config = test::config_without_time_budget();
    SyntheticRenderer renderer{config.camera, config.target};
    Detector detector{config.camera, config.target, config.detector};
    Image image{config.camera.width, config.camera.height};

    RenderTruth render(const SceneParams& s) { return renderer.render(s, image.mutable_view()); }
};

using DetectorTest = Fixture;

TEST_F(DetectorTest, HeadOnUprightTargetGivesIdentityRotationAndModelOrder) {
    SceneParams s;
    s.T_camera_target = pose(0, 0, 500, 0, 0, 0);
    const RenderTruth t = render(s);
    const Detection& d = detector.detect(image.view());
    ASSERT_TRUE(d.found) << d.reason;
    EXPECT_LT(max_point_error(d, t), 0.05);
    // Upright: P1 top-left, P2 top-right, P3 bottom-right, P4 bottom-left, P5 top middle.
    EXPECT_LT(d.points_px[0].x(), d.points_px[1].x());
    EXPECT_LT(d.points_px[0].y(), d.points_px[3].y());
    EXPECT_NEAR(d.points_px[4].x(), 0.5 * (d.points_px[0].x() + d.points_px[1].x()), 0.1);
    EXPECT_LT(rotation_angle_between(d.pose.T_camera_target.linear(), Eigen::Matrix3d::Identity()), 0.05 * kDeg);
    EXPECT_NEAR(d.pose.T_camera_target.translation().z(), 500.0, 0.1);
    EXPECT_LT(d.pose.rms_px, 0.05);
}

TEST_F(DetectorTest, CentreIsTheProjectedCircleCentreNotTheAreaCentroid) {
    // The case: ~18 cm, 60° tilt. The rings' area centroids are far off; the centres are not.
    // (A lens a little soft, as real ones are: with perfectly sharp edges the bias left is ~0.05 px.)
    SceneParams s;
    s.T_camera_target = pose(0, 0, 200, 60, 0, 0);
    s.supersample = 16;
    s.blur_sigma_px = 0.8;
    const RenderTruth t = render(s);
    ASSERT_TRUE(t.target_present);
    const Detection& d = detector.detect(image.view());
    ASSERT_TRUE(d.found) << d.reason;
    double worst_centroid = 0.0;
    for (int i = 0; i < kTargetPoints; ++i) {
        EXPECT_LT((d.points_px[i] - t.points_px[i]).norm(), 0.03) << "ring " << i + 1;
        worst_centroid = std::max(worst_centroid, (d.cccs[i].centroid_px - t.points_px[i]).norm());
        EXPECT_TRUE(d.cccs[i].concentric) << "ring " << i + 1;
    }
    EXPECT_GT(worst_centroid, 0.5);  // the bias the conic method removes is real here (~20× the error)
}

TEST_F(DetectorTest, RandomScenesAcrossTheEnvelopeAreFoundAndAccurate) {
    SceneEnvelope env;
    int found = 0;
    std::vector<double> centre_err, rot_err, trans_err;
    const int n = 60;
    for (int i = 0; i < n; ++i) {
        const SceneParams s = sample_scene(renderer, env, 1000 + i);
        const RenderTruth t = render(s);
        const Detection& d = detector.detect(image.view());
        if (!d.found) continue;
        ++found;
        // When it says found, the points are right.
        ASSERT_LT(max_point_error(d, t), 1.0) << "scene " << i;
        for (int k = 0; k < kTargetPoints; ++k) centre_err.push_back((d.points_px[k] - t.points_px[k]).norm());
        trans_err.push_back((d.pose.T_camera_target.translation() - t.T_camera_target.translation()).norm());
        rot_err.push_back(rotation_angle_between(d.pose.T_camera_target.linear(), t.T_camera_target.linear()) / kDeg);
    }
    EXPECT_GE(found, n - 3);  // 99.4% on 1000 scenes (teleaid evaluate); 60 is a smoke-sized sample
    auto median = [](std::vector<double> v) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        return v[v.size() / 2];
    };
    EXPECT_LT(median(centre_err), 0.05);
    EXPECT_LT(median(trans_err), 0.3);
    EXPECT_LT(median(rot_err), 0.05);
}

TEST_F(DetectorTest, IncompleteTargetsAndDecoysAreNeverFound) {
    SceneEnvelope env;
    for (int i = 0; i < 30; ++i) {
        SceneParams s = sample_scene(renderer, env, 5000 + i);
        switch (i % 3) {
            case 0: s.ring_present[i % 5] = false; break;                                // 4 of 5
            case 1: s.ring_present[i % 5] = s.ring_present[(i + 1) % 5] = false; break;  // 3 of 5
            default: s.ring_present = {false, false, false, false, false};               // none
        }
        s.decoys = 4;
        s.extra_cccs = 1 + i % 3;
        render(s);
        const Detection& d = detector.detect(image.view());
        EXPECT_FALSE(d.found) << "scene " << i;
        EXPECT_STRNE(d.reason, "");
    }
}

TEST_F(DetectorTest, ImageOfTheWrongSizeIsRefusedWithAReason) {
    Image other(320, 240, 200);
    const Detection& d = detector.detect(other.view());
    EXPECT_FALSE(d.found);
    EXPECT_NE(std::string(d.reason).find("size"), std::string::npos);
}

TEST_F(DetectorTest, DetectAllocatesNothingOnceConfigured) {
    SceneParams s = sample_scene(renderer, SceneEnvelope{}, 77);
    s.decoys = 4;
    s.clutter = 10;
    render(s);
    detector.detect(image.view());  // first call may settle any lazy sizing
    {
        testing::AllocationCounter counter;
        for (int k = 0; k < 3; ++k) detector.detect(image.view());
        EXPECT_EQ(counter.count(), 0);
    }
}

TEST_F(DetectorTest, ContrastControlsChangeWhatIsDark) {
    // Threshold offset (operator control): pushing the threshold far below the ring's grey makes
    // the rings vanish; the default finds them.
    SceneParams s;
    s.T_camera_target = pose(10, -5, 450, 15, -10, 30);
    s.contrast = 0.5;
    render(s);
    ASSERT_TRUE(detector.detect(image.view()).found);
    ThresholdParams p = config.detector.threshold;
    p.threshold_offset = -120;
    detector.set_threshold_params(p);
    EXPECT_FALSE(detector.detect(image.view()).found);
}

// TELEAID_SHARED_DIR/eval-sample: sixteen frames from an independent renderer, with truth.
TEST(EvalSample, AgreesWithTheIndependentRenderer) {
    const std::string dir = std::string(TELEAID_SHARED_DIR) + "/eval-sample";
    std::ifstream truth_file(dir + "/truth.jsonl");
    if (!truth_file) GTEST_SKIP() << "no " << dir << " (configure with -DTELEAID_SHARED_DIR=DIR holding eval-sample/)";
    auto config = load_config(dir + "/config.toml");
    ASSERT_TRUE(config.ok()) << config.message();
    Detector detector(config->camera, config->target, config->detector);
    std::string line;
    int frames = 0;
    while (std::getline(truth_file, line)) {
        if (line.empty()) continue;
        // Minimal field extraction: "image", "points_px" and "T_camera_target" of each line.
        auto numbers_after = [&](const std::string& key, int count) {
            std::vector<double> v;
            std::size_t pos = line.find("\"" + key + "\"");
            pos = line.find('[', pos);
            while (static_cast<int>(v.size()) < count && pos != std::string::npos) {
                pos = line.find_first_of("-0123456789", pos);
                char* end = nullptr;
                v.push_back(std::strtod(line.c_str() + pos, &end));
                pos = static_cast<std::size_t>(end - line.c_str());
            }
            return v;
        };
        const std::size_t a = line.find("\"image\": \"") + 10;
        const std::string name = line.substr(a, line.find('"', a) - a);
        const auto pts = numbers_after("points_px", 10);
        const auto T = numbers_after("T_camera_target", 16);
        auto image = read_pgm(dir + "/" + name);
        ASSERT_TRUE(image.ok()) << image.message();
        const Detection& d = detector.detect(image->view());
        ASSERT_TRUE(d.found) << name << ": " << d.reason;
        for (int i = 0; i < kTargetPoints; ++i)
            EXPECT_LT((d.points_px[i] - Eigen::Vector2d(pts[2 * i], pts[2 * i + 1])).norm(), 0.15)
                << name << " P" << i + 1;
        const Eigen::Vector3d t_true(T[3], T[7], T[11]);
        EXPECT_LT((d.pose.T_camera_target.translation() - t_true).norm(), 1.5) << name;
        Eigen::Matrix3d R_true;
        R_true << T[0], T[1], T[2], T[4], T[5], T[6], T[8], T[9], T[10];
        EXPECT_LT(rotation_angle_between(d.pose.T_camera_target.linear(), R_true), 0.3 * kDeg) << name;
        ++frames;
    }
    EXPECT_EQ(frames, 16);
}

}  // namespace
}  // namespace teleaid
