// The TOML config: the default file, the keys docs/DESIGN.md "Configuration" fixes, and the errors people see.
#include <cmath>
#include <fstream>
#include <iterator>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "teleaid/capture/source_params.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/geometry/transform.hpp"

namespace teleaid {
namespace {

bool contains(const std::string& haystack, const std::string& needle) {
    return haystack.find(needle) != std::string::npos;
}

std::string error_of(const std::string& text) {
    auto c = parse_config(text, "teleaid.toml");
    return c.ok() ? std::string("<parsed ok>") : c.message();
}

std::string default_file_path() { return std::string(TELEAID_SOURCE_DIR) + "/firmware-config/teleaid.toml"; }

TEST(Config, DefaultFileEqualsEmbeddedText) {
    std::ifstream in(default_file_path(), std::ios::binary);
    ASSERT_TRUE(in.good()) << default_file_path();
    const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(file, std::string(default_config_text()))
        << "firmware-config/teleaid.toml and default_config_text() differ: copy the file into config.cpp";
}

TEST(Config, DefaultIsThePapersTargetAndStructDefaults) {
    const Config c = default_config();
    EXPECT_EQ(c.source_path, "<embedded>");
    EXPECT_EQ(c.camera.width, 640);
    EXPECT_EQ(c.camera.height, 480);
    EXPECT_DOUBLE_EQ(c.camera.fx, 580.0);
    EXPECT_DOUBLE_EQ(c.camera.fy, 580.0);
    EXPECT_DOUBLE_EQ(c.camera.cx, 319.5);
    EXPECT_DOUBLE_EQ(c.camera.cy, 239.5);
    const std::array<double, 5> dist{-0.25, 0.08, 0.0, 0.0, 0.0};
    EXPECT_EQ(c.camera.distortion, dist);

    const TargetModel t;
    EXPECT_DOUBLE_EQ(c.target.ring_outer_diameter_mm, t.ring_outer_diameter_mm);
    EXPECT_DOUBLE_EQ(c.target.ring_inner_diameter_mm, t.ring_inner_diameter_mm);
    EXPECT_DOUBLE_EQ(c.target.card_margin_mm, t.card_margin_mm);
    for (int i = 0; i < kTargetPoints; ++i) EXPECT_EQ(c.target.points_mm[i], t.points_mm[i]) << "P" << i + 1;

    // The file documents the struct defaults: each value must equal its struct's default.
    const DetectorParams d;
    const DetectorParams& g = c.detector;
    EXPECT_EQ(g.threshold.tile_px, d.threshold.tile_px);
    EXPECT_EQ(g.threshold.min_contrast, d.threshold.min_contrast);
    EXPECT_DOUBLE_EQ(g.threshold.noise_factor, d.threshold.noise_factor);
    EXPECT_EQ(g.threshold.threshold_offset, d.threshold.threshold_offset);
    EXPECT_DOUBLE_EQ(g.threshold.hysteresis_sigmas, d.threshold.hysteresis_sigmas);
    EXPECT_DOUBLE_EQ(g.threshold.hysteresis_max_fraction, d.threshold.hysteresis_max_fraction);
    EXPECT_EQ(g.components.min_ring_area_px, d.components.min_ring_area_px);
    EXPECT_EQ(g.ccc.min_hole_area_px, d.ccc.min_hole_area_px);
    EXPECT_DOUBLE_EQ(g.ccc.centroid_tolerance_px, d.ccc.centroid_tolerance_px);
    EXPECT_DOUBLE_EQ(g.ccc.centroid_tolerance_rel, d.ccc.centroid_tolerance_rel);
    EXPECT_DOUBLE_EQ(g.ccc.min_area_ratio, d.ccc.min_area_ratio);
    EXPECT_DOUBLE_EQ(g.ccc.max_area_ratio, d.ccc.max_area_ratio);
    EXPECT_DOUBLE_EQ(g.ccc.ellipse_fill_tolerance, d.ccc.ellipse_fill_tolerance);
    EXPECT_EQ(g.ccc.rays, d.ccc.rays);
    EXPECT_DOUBLE_EQ(g.ccc.max_ratio_deviation, d.ccc.max_ratio_deviation);
    EXPECT_DOUBLE_EQ(g.ccc.max_degeneracy, d.ccc.max_degeneracy);
    EXPECT_EQ(g.ccc.max_candidates, d.ccc.max_candidates);
    EXPECT_DOUBLE_EQ(g.target.p5_tolerance_rel, d.target.p5_tolerance_rel);
    EXPECT_DOUBLE_EQ(g.target.max_reprojection_rms_px, d.target.max_reprojection_rms_px);
    EXPECT_DOUBLE_EQ(g.target.max_size_mismatch, d.target.max_size_mismatch);
    EXPECT_EQ(g.pose.max_iterations, d.pose.max_iterations);
    EXPECT_EQ(c.pose_error_mode, PoseErrorMode::exact);
    EXPECT_TRUE(c.T_tool_camera.matrix().isApprox(Transform::Identity().matrix()));
}

TEST(Config, LoadsTheDefaultFileFromDisk) {
    auto c = load_config(default_file_path());
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->source_path, default_file_path());
    EXPECT_DOUBLE_EQ(c->camera.distortion[0], -0.25);
}

TEST(Config, MissingFileNamed) {
    auto c = load_config("/nonexistent/dir/teleaid.toml");
    ASSERT_FALSE(c.ok());
    EXPECT_TRUE(contains(c.message(), "/nonexistent/dir/teleaid.toml")) << c.message();
}

TEST(Config, DesignKeysAcceptedAsWritten) {
    // The eval-sample's config.toml, verbatim.
    const std::string text = R"(# camera + target of this evaluation set (keys per INTERFACE.md)
[camera]
width = 640
height = 480
fx = 580.0
fy = 580.0
cx = 319.5
cy = 239.5
distortion = [-0.25, 0.08, 0.0, 0.0, 0.0]

[target]
ring_outer_diameter_mm = 20.0
ring_inner_diameter_mm = 10.0
points_mm = [[-82.5, -31.5, 0.0], [82.5, -31.5, 0.0], [82.5, 31.5, 0.0], [-82.5, 31.5, 0.0], [0.0, -31.5, 0.0]]
)";
    auto c = parse_config(text, "config.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->source_path, "config.toml");
    EXPECT_EQ(c->camera.width, 640);
    EXPECT_DOUBLE_EQ(c->camera.cy, 239.5);
    EXPECT_DOUBLE_EQ(c->camera.distortion[1], 0.08);
    EXPECT_DOUBLE_EQ(c->target.ring_inner_diameter_mm, 10.0);
    EXPECT_EQ(c->target.points_mm[4], Eigen::Vector3d(0.0, -31.5, 0.0));
    EXPECT_EQ(c->target.points_mm[2], Eigen::Vector3d(82.5, 31.5, 0.0));
}

TEST(Config, MissingKeysKeepStructDefaultsAndPresentOnesOverride) {
    auto empty = parse_config("", "e.toml");
    ASSERT_TRUE(empty.ok()) << empty.message();
    EXPECT_EQ(empty->camera.width, CameraModel{}.width);
    EXPECT_EQ(empty->detector.ccc.rays, CccParams{}.rays);

    auto c = parse_config("[camera]\nfx = 600\nwidth = 320\ncx = 159.5\n[ccc]\nrays = 32\n", "p.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_DOUBLE_EQ(c->camera.fx, 600.0);  // an integer where a float is expected
    EXPECT_EQ(c->camera.width, 320);
    EXPECT_DOUBLE_EQ(c->camera.cx, 159.5);
    EXPECT_DOUBLE_EQ(c->camera.fy, CameraModel{}.fy);
    EXPECT_EQ(c->camera.height, CameraModel{}.height);
    EXPECT_EQ(c->detector.ccc.rays, 32);
    EXPECT_EQ(c->detector.ccc.max_candidates, CccParams{}.max_candidates);
}

// [source] libv4l2 (issue 13: a CSI camera under libcamerify needs capture without libv4l2).
TEST(Config, Libv4l2IsAutoYesOrNoAndAutoStepsAsideForLibcamerify) {
    auto c = parse_config("[source]\nkind = \"v4l2\"\nlibv4l2 = \"no\"\n", "s.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->source.libv4l2, "no");
    auto d = parse_config("", "d.toml");
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->source.libv4l2, "auto");
    auto bad = parse_config("[source]\nkind = \"v4l2\"\nlibv4l2 = \"maybe\"\n", "b.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("b.toml:3: key 'source.libv4l2'"), std::string::npos) << bad.message();

    EXPECT_TRUE(resolve_libv4l2("yes", "/usr/lib/aarch64-linux-gnu/v4l2-compat.so"));
    EXPECT_FALSE(resolve_libv4l2("no", nullptr));
    EXPECT_TRUE(resolve_libv4l2("auto", nullptr));
    EXPECT_TRUE(resolve_libv4l2("auto", "/usr/lib/x86_64-linux-gnu/libfaketime.so.1"));
    // libcamerify's LD_PRELOAD (the layer's path, possibly after others).
    EXPECT_FALSE(resolve_libv4l2("auto", "/usr/lib/aarch64-linux-gnu/v4l2-compat.so"));
    EXPECT_FALSE(resolve_libv4l2("auto", "libother.so /usr/lib/aarch64-linux-gnu/libcamera/v4l2-compat.so"));
}

TEST(Config, UnknownKeyNamesFileLineAndKey) {
    EXPECT_EQ(error_of("[camera]\nwidth = 640\nfxx = 580.0\n"), "teleaid.toml:3: unknown key 'camera.fxx'");
    const std::string section = error_of("# comment\n\n[cameras]\nwidth = 640\n");
    EXPECT_TRUE(contains(section, "teleaid.toml:3:")) << section;
    EXPECT_TRUE(contains(section, "cameras")) << section;
    const std::string root = error_of("speed = 3\n");
    EXPECT_TRUE(contains(root, "teleaid.toml:1:")) << root;
    EXPECT_TRUE(contains(root, "speed")) << root;
    const std::string deep = error_of("[pose_error]\nmode = \"exact\"\n\n\ntool_camera_rotaton_deg = [0, 0, 0]\n");
    EXPECT_EQ(deep, "teleaid.toml:5: unknown key 'pose_error.tool_camera_rotaton_deg'");
}

TEST(Config, WrongTypeNamesKeyAndTypes) {
    EXPECT_EQ(error_of("[camera]\nfx = \"580\"\n"), "teleaid.toml:2: key 'camera.fx': expected a number, got string");
    const std::string i = error_of("[camera]\nwidth = 640.5\n");
    EXPECT_TRUE(contains(i, "teleaid.toml:2: key 'camera.width': expected an integer")) << i;
    const std::string t = error_of("camera = 5\n");
    EXPECT_TRUE(contains(t, "teleaid.toml:1:")) << t;
    EXPECT_TRUE(contains(t, "expected a table")) << t;
    const std::string m = error_of("[pose_error]\nmode = 1\n");
    EXPECT_TRUE(contains(m, "key 'pose_error.mode': expected a string")) << m;
}

TEST(Config, SyntaxErrorHasLineAndColumn) {
    const std::string e = error_of("[camera]\nwidth = 640\nfx = = 3\n");
    EXPECT_EQ(e.rfind("teleaid.toml:3:", 0), 0u) << e;
    // FILE:LINE:COL: description
    const auto second_colon = e.find(':', std::string("teleaid.toml:3").size());
    ASSERT_NE(second_colon, std::string::npos);
    EXPECT_TRUE(std::isdigit(static_cast<unsigned char>(e[second_colon + 1]))) << e;
}

TEST(Config, DistortionMustBeFiveNumbers) {
    const std::string four = error_of("[camera]\ndistortion = [0.1, 0.0, 0.0, 0.0]\n");
    EXPECT_TRUE(contains(four, "teleaid.toml:2: key 'camera.distortion'")) << four;
    EXPECT_TRUE(contains(four, "exactly 5")) << four;
    const std::string text = error_of("[camera]\ndistortion = [0.1, 0.0, \"x\", 0.0, 0.0]\n");
    EXPECT_TRUE(contains(text, "element 3")) << text;
    EXPECT_TRUE(contains(text, "got string")) << text;
    EXPECT_TRUE(contains(error_of("[camera]\ndistortion = 0.1\n"), "expected an array")) << "scalar";
}

TEST(Config, RingDiametersMustNest) {
    const std::string eq = error_of("[target]\nring_outer_diameter_mm = 20\nring_inner_diameter_mm = 20\n");
    EXPECT_TRUE(contains(eq, "teleaid.toml:3: key 'target.ring_inner_diameter_mm'")) << eq;
    EXPECT_TRUE(contains(eq, "smaller")) << eq;
    EXPECT_NE(error_of("[target]\nring_inner_diameter_mm = 25\n"), "<parsed ok>");  // against the default outer
    EXPECT_TRUE(contains(error_of("[target]\nring_outer_diameter_mm = -1\n"), "must be > 0"));
    EXPECT_TRUE(contains(error_of("[target]\nring_inner_diameter_mm = 0\n"), "must be > 0"));
}

TEST(Config, TheCardMustHoldTheRings) {
    const std::string small = error_of("[target]\nring_outer_diameter_mm = 20\ncard_margin_mm = 9\n");
    EXPECT_TRUE(contains(small, "teleaid.toml:3: key 'target.card_margin_mm'")) << small;
    EXPECT_TRUE(contains(small, "at least the outer radius (10)")) << small;
    EXPECT_EQ(error_of("[target]\ncard_margin_mm = 10\n"), "<parsed ok>");
    // Not given: at least the rings' radius, whatever their size.
    auto big = parse_config("[target]\nring_outer_diameter_mm = 50\nring_inner_diameter_mm = 20\n", "t.toml");
    ASSERT_TRUE(big.ok()) << big.message();
    EXPECT_DOUBLE_EQ(big.value().target.card_margin_mm, 25.0);
}

TEST(Config, PointsMustBeFiveTriples) {
    const std::string four = error_of("[target]\npoints_mm = [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]\n");
    EXPECT_TRUE(contains(four, "key 'target.points_mm'")) << four;
    EXPECT_TRUE(contains(four, "exactly 5")) << four;
    const std::string pair =
        error_of("[target]\npoints_mm = [\n [0,0,0],\n [1,0,0],\n [1,1],\n [0,1,0],\n [0.5,0,0],\n]\n");
    EXPECT_TRUE(contains(pair, "teleaid.toml:5:")) << pair;
    EXPECT_TRUE(contains(pair, "point 3")) << pair;
    auto ok = parse_config("[target]\npoints_mm = [[0,0,1],[10,0,2],[10,5,3],[0,5,4],[5,0,5]]\n", "t.toml");
    ASSERT_TRUE(ok.ok()) << ok.message();
    EXPECT_EQ(ok->target.points_mm[3], Eigen::Vector3d(0, 5, 4));
}

TEST(Config, RangeChecks) {
    EXPECT_TRUE(contains(error_of("[camera]\nwidth = 8\n"), "key 'camera.width': must be in 16..8192, got 8"));
    EXPECT_TRUE(contains(error_of("[camera]\nheight = 9000\n"), "camera.height"));
    EXPECT_TRUE(contains(error_of("[camera]\nfx = 0\n"), "key 'camera.fx': must be > 0"));
    EXPECT_TRUE(contains(error_of("[camera]\nfy = -580\n"), "camera.fy"));
    EXPECT_TRUE(contains(error_of("[camera]\ncx = 640\n"), "key 'camera.cx'"));
    EXPECT_TRUE(contains(error_of("[camera]\ncy = -1\n"), "key 'camera.cy'"));
    // A smaller sensor with the default principal point: cx is then off the sensor.
    EXPECT_TRUE(contains(error_of("[camera]\nwidth = 100\n"), "camera.cx"));
    EXPECT_TRUE(contains(error_of("[camera]\nfx = nan\n"), "finite"));
    EXPECT_TRUE(contains(error_of("[threshold]\ntile_px = 2\n"), "threshold.tile_px"));
    EXPECT_TRUE(contains(error_of("[threshold]\ntile_px = 65\n"), "threshold.tile_px"));
    EXPECT_TRUE(contains(error_of("[threshold]\nmin_contrast = 300\n"), "threshold.min_contrast"));
    EXPECT_TRUE(contains(error_of("[threshold]\nhysteresis_max_fraction = 0.8\n"), "hysteresis_max_fraction"));
    EXPECT_TRUE(contains(error_of("[ccc]\nrays = 8\n"), "ccc.rays"));
    EXPECT_TRUE(contains(error_of("[ccc]\nrays = 257\n"), "ccc.rays"));
    EXPECT_TRUE(contains(error_of("[ccc]\nmin_area_ratio = 5\nmax_area_ratio = 4\n"), "ccc.max_area_ratio"));
    EXPECT_TRUE(contains(error_of("[ccc]\nellipse_fill_tolerance = 0\n"), "ccc.ellipse_fill_tolerance"));
    EXPECT_TRUE(contains(error_of("[target_match]\nmax_reprojection_rms_px = 0\n"), "max_reprojection_rms_px"));
    EXPECT_TRUE(contains(error_of("[pose]\nmax_iterations = 0\n"), "pose.max_iterations"));
    EXPECT_TRUE(contains(error_of("[components]\nmin_ring_area_px = 0\n"), "components.min_ring_area_px"));
    EXPECT_TRUE(contains(error_of("[pose_error]\nmode = \"approx\"\n"), "pose_error.mode"));
}

TEST(Config, EveryDetectorSectionReadsIntoItsStruct) {
    auto c = parse_config(R"([threshold]
tile_px = 16
min_contrast = 30
noise_factor = 5
threshold_offset = -4
hysteresis_sigmas = 2.5
hysteresis_max_fraction = 0.1
[components]
min_ring_area_px = 20
[ccc]
min_hole_area_px = 4
centroid_tolerance_px = 1.5
centroid_tolerance_rel = 0.1
min_area_ratio = 1.5
max_area_ratio = 8.0
ellipse_fill_tolerance = 0.3
rays = 128
max_ratio_deviation = 0.5
max_degeneracy = 0.3
max_candidates = 20
[target_match]
p5_tolerance_rel = 0.4
max_reprojection_rms_px = 1.2
max_size_mismatch = 0.3
[pose]
max_iterations = 50
[pose_error]
mode = "paper"
)",
                          "all.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    const DetectorParams& d = c->detector;
    EXPECT_EQ(d.threshold.tile_px, 16);
    EXPECT_EQ(d.threshold.min_contrast, 30);
    EXPECT_DOUBLE_EQ(d.threshold.noise_factor, 5.0);
    EXPECT_EQ(d.threshold.threshold_offset, -4);
    EXPECT_DOUBLE_EQ(d.threshold.hysteresis_sigmas, 2.5);
    EXPECT_DOUBLE_EQ(d.threshold.hysteresis_max_fraction, 0.1);
    EXPECT_EQ(d.components.min_ring_area_px, 20);
    EXPECT_EQ(d.ccc.min_hole_area_px, 4);
    EXPECT_DOUBLE_EQ(d.ccc.centroid_tolerance_px, 1.5);
    EXPECT_DOUBLE_EQ(d.ccc.centroid_tolerance_rel, 0.1);
    EXPECT_DOUBLE_EQ(d.ccc.min_area_ratio, 1.5);
    EXPECT_DOUBLE_EQ(d.ccc.max_area_ratio, 8.0);
    EXPECT_DOUBLE_EQ(d.ccc.ellipse_fill_tolerance, 0.3);
    EXPECT_EQ(d.ccc.rays, 128);
    EXPECT_DOUBLE_EQ(d.ccc.max_ratio_deviation, 0.5);
    EXPECT_DOUBLE_EQ(d.ccc.max_degeneracy, 0.3);
    EXPECT_EQ(d.ccc.max_candidates, 20);
    EXPECT_DOUBLE_EQ(d.target.p5_tolerance_rel, 0.4);
    EXPECT_DOUBLE_EQ(d.target.max_reprojection_rms_px, 1.2);
    EXPECT_DOUBLE_EQ(d.target.max_size_mismatch, 0.3);
    EXPECT_EQ(d.pose.max_iterations, 50);
    EXPECT_EQ(c->pose_error_mode, PoseErrorMode::paper);
}

TEST(Config, ToolCameraTransformFromRotationAndTranslation) {
    // Pitch 90° alone: Rx(90°) takes the camera's y axis to the tool's z axis.
    auto c = parse_config(
        "[pose_error]\ntool_camera_translation_mm = [10, 20, 30]\ntool_camera_rotation_deg = [90, 0, 0]\n", "t.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    const Transform& T = c->T_tool_camera;
    EXPECT_TRUE((T * Eigen::Vector3d(0, 0, 0)).isApprox(Eigen::Vector3d(10, 20, 30)));
    EXPECT_TRUE((T * Eigen::Vector3d(0, 1, 0)).isApprox(Eigen::Vector3d(10, 20, 31), 1e-12));
    EXPECT_TRUE((T * Eigen::Vector3d(0, 0, 1)).isApprox(Eigen::Vector3d(10, 19, 30), 1e-12));

    // Yaw 90°: x → −z. Roll 90°: x → y.
    auto yaw = parse_config("[pose_error]\ntool_camera_rotation_deg = [0, 90, 0]\n", "y.toml");
    ASSERT_TRUE(yaw.ok());
    EXPECT_TRUE((yaw->T_tool_camera.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
    auto roll = parse_config("[pose_error]\ntool_camera_rotation_deg = [0, 0, 90]\n", "r.toml");
    ASSERT_TRUE(roll.ok());
    EXPECT_TRUE((roll->T_tool_camera.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));

    // All three: R = Rz(roll) Ry(yaw) Rx(pitch), written out by hand.
    auto all = parse_config("[pose_error]\ntool_camera_rotation_deg = [10, 20, 30]\n", "a.toml");
    ASSERT_TRUE(all.ok());
    const double a = 10 * std::numbers::pi / 180, b = 20 * std::numbers::pi / 180, g = 30 * std::numbers::pi / 180;
    Eigen::Matrix3d Rx, Ry, Rz;
    Rx << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    Ry << std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b);
    Rz << std::cos(g), -std::sin(g), 0, std::sin(g), std::cos(g), 0, 0, 0, 1;
    EXPECT_TRUE(all->T_tool_camera.linear().isApprox(Rz * Ry * Rx, 1e-12));
    EXPECT_TRUE(all->T_tool_camera.translation().isZero());

    const std::string bad = error_of("[pose_error]\ntool_camera_translation_mm = [1, 2]\n");
    EXPECT_TRUE(contains(bad, "pose_error.tool_camera_translation_mm")) << bad;
}

// One backoff ([source] reopen_*_ms); the start-up retry's old [service] names still set it,
// with a warning naming file, line and key, unless the new names are given too.
TEST(Config, DeprecatedRetryKeysSetTheOneBackoffWithAWarning) {
    auto old_names = parse_config("[service]\nretry_initial_ms = 300\nretry_max_ms = 9000\n", "old.toml");
    ASSERT_TRUE(old_names.ok()) << old_names.message();
    EXPECT_EQ(old_names->source.reopen_min_ms, 300);
    EXPECT_EQ(old_names->source.reopen_max_ms, 9000);
    ASSERT_EQ(old_names->warnings.size(), 2u);
    EXPECT_TRUE(contains(old_names->warnings[0],
                         "old.toml:2: key 'service.retry_initial_ms': deprecated: use "
                         "source.reopen_min_ms"))
        << old_names->warnings[0];
    EXPECT_TRUE(contains(old_names->warnings[1], "old.toml:3: key 'service.retry_max_ms'")) << old_names->warnings[1];

    auto both = parse_config("[source]\nreopen_min_ms = 50\n[service]\nretry_initial_ms = 300\n", "both.toml");
    ASSERT_TRUE(both.ok()) << both.message();
    EXPECT_EQ(both->source.reopen_min_ms, 50);
    ASSERT_EQ(both->warnings.size(), 1u);
    EXPECT_TRUE(contains(both->warnings[0], "source.reopen_min_ms is used")) << both->warnings[0];

    EXPECT_TRUE(default_config().warnings.empty()) << default_config().warnings.front();
    auto bad = parse_config("[service]\nretry_initial_ms = 6000\nretry_max_ms = 100\n", "bad.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_TRUE(contains(bad.message(), "bad.toml:3: key 'service.retry_max_ms'")) << bad.message();
}

}  // namespace
}  // namespace teleaid
