// Camera calibration: the grid target and its numbering, detection on synthetic views (partial
// grids, decoys, a view without the grid), Zhang + Levenberg–Marquardt against the known camera,
// the [camera] TOML through teleaid's config reader, the camera-info YAML, the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "teleaid/calib/calibrate_images.hpp"
#include "teleaid/calib/calibration.hpp"
#include "teleaid/calib/camera_file.hpp"
#include "teleaid/calib/grid_detector.hpp"
#include "teleaid/calib/grid_renderer.hpp"
#include "teleaid/calib/grid_target.hpp"
#include "teleaid/calib/target_print.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/atomic_file.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/image/y4m.hpp"

namespace teleaid {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const GridTarget& default_target() {
    static const GridTarget t = *make_grid_target(7, 9, 20.0);
    return t;
}

std::string temp_dir(const std::string& name) {
    const auto dir =
        std::filesystem::temp_directory_path() / ("teleaid_calib_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    return dir.string();
}

// --- the target --------------------------------------------------------------------------

TEST(GridTarget, DefaultLayoutDecodesEveryBlockUniquely) {
    const GridTarget& t = default_target();
    ASSERT_EQ(t.size(), 63);
    ASSERT_EQ(t.kind_ratio_sq.size(), 2u);
    EXPECT_NEAR(t.kind_ratio_sq[0], 4.0, 1e-9);  // ordinary rings: outer / inner = 2
    EXPECT_NEAR(t.kind_ratio_sq[1], 9.0, 1e-9);  // markers: 3
    ASSERT_GE(t.decode_block, 2);
    ASSERT_LE(t.decode_block, 4);
    const int q = t.decode_block;
    // Every q×q block, seen in any of the four rotations, lands on its own place only.
    for (int r0 = 0; r0 + q <= t.rows; ++r0)
        for (int c0 = 0; c0 + q <= t.cols; ++c0)
            for (int rot = 0; rot < 4; ++rot) {
                std::vector<LatticeCell> cells;
                for (int b = 0; b < q; ++b)
                    for (int a = 0; a < q; ++a) {
                        // Observed lattice = R^-rot (target − origin) + an arbitrary shift.
                        int x = a, y = b;
                        for (int k = 0; k < (4 - rot) % 4; ++k) std::swap(x, y), x = -x;
                        cells.push_back(
                            LatticeCell{x + 5, y - 3, t.kind[static_cast<std::size_t>(t.id(r0 + b, c0 + a))]});
                    }
                std::vector<Placement> placements;
                ASSERT_EQ(count_placements(t, cells, &placements), 1)
                    << "block at row " << r0 << " col " << c0 << " rotation " << rot;
                for (std::size_t i = 0; i < cells.size(); ++i) {
                    int col, row;
                    placements[0].apply(cells[i].a, cells[i].b, col, row);
                    EXPECT_EQ(t.id(row, col), t.id(r0 + static_cast<int>(i) / q, c0 + static_cast<int>(i) % q));
                }
            }
}

TEST(GridTarget, TooSmallABlockIsAmbiguous) {
    const GridTarget& t = default_target();
    // One ordinary circle fits many places: the detector must refuse such a view.
    EXPECT_GT(count_placements(t, {LatticeCell{0, 0, 0}}, nullptr), 1);
}

TEST(GridTarget, TomlRoundTripAndErrors) {
    const GridTarget& t = default_target();
    auto back = parse_grid_target(grid_target_toml(t), "target.toml");
    ASSERT_TRUE(back) << back.message();
    EXPECT_EQ(back->rows, t.rows);
    EXPECT_EQ(back->cols, t.cols);
    EXPECT_DOUBLE_EQ(back->pitch_mm, t.pitch_mm);
    ASSERT_EQ(back->points_mm.size(), t.points_mm.size());
    for (std::size_t i = 0; i < t.points_mm.size(); ++i) {
        EXPECT_LT((back->points_mm[i] - t.points_mm[i]).norm(), 1e-9);
        EXPECT_EQ(back->kind[i], t.kind[i]);
        EXPECT_DOUBLE_EQ(back->inner_diameters_mm[i], t.inner_diameters_mm[i]);
    }
    EXPECT_EQ(back->decode_block, t.decode_block);
    // The origin is the grid's centre, x along a row: the pose target's convention.
    EXPECT_LT((t.points_mm[static_cast<std::size_t>(t.id(3, 4))]).norm(), 1e-12);
    EXPECT_NEAR(t.points_mm[1].x() - t.points_mm[0].x(), 20.0, 1e-12);

    auto bad = parse_grid_target(
        "[grid]\nrows = 7\ncols = 9\npitch_mm = 20\n[target]\nring_outer_diameter_mm = 14\n"
        "ring_inner_diameter_mm = 7\nspeling = 3\n",
        "bad.toml");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.message().find("bad.toml:8"), std::string::npos) << bad.message();
    EXPECT_NE(bad.message().find("speling"), std::string::npos) << bad.message();
    // All circles alike: no numbering is possible, and the loader says so.
    auto plain = parse_grid_target(
        "[grid]\nrows = 7\ncols = 9\npitch_mm = 20\n[target]\nring_outer_diameter_mm = 14\n"
        "ring_inner_diameter_mm = 7\n",
        "plain.toml");
    ASSERT_FALSE(plain);
    EXPECT_NE(plain.message().find("markers"), std::string::npos) << plain.message();
}

TEST(GridTarget, PrintsPngAndPdfAtPhysicalSize) {
    const std::string dir = temp_dir("print");
    PrintLayout layout;
    layout.dpi = 100.0;
    ASSERT_TRUE(write_target_png(default_target(), dir + "/t.png", layout));
    ASSERT_TRUE(write_target_pdf(default_target(), dir + "/t.pdf", layout));
    double w, h, bar;
    print_page_size(default_target(), layout, w, h, bar);
    EXPECT_DOUBLE_EQ(w, 200.0);  // 8 pitches + a pitch of margin on each side
    EXPECT_DOUBLE_EQ(h, 160.0);
    std::ifstream png(dir + "/t.png", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(png)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 33u);
    const auto be32 = [&](std::size_t o) {
        return (std::uint32_t(std::uint8_t(bytes[o])) << 24) | (std::uint32_t(std::uint8_t(bytes[o + 1])) << 16) |
               (std::uint32_t(std::uint8_t(bytes[o + 2])) << 8) | std::uint32_t(std::uint8_t(bytes[o + 3]));
    };
    EXPECT_EQ(be32(16), static_cast<std::uint32_t>(std::ceil(200.0 / 25.4 * 100.0)));  // IHDR width
    EXPECT_NE(bytes.find("pHYs"), std::string::npos);
    std::ifstream pdf(dir + "/t.pdf");
    std::string text((std::istreambuf_iterator<char>(pdf)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text.rfind("%PDF-1.4", 0), 0u);
    EXPECT_NE(text.find("/MediaBox [0 0 566.929 453.543]"), std::string::npos);  // 200 × 160 mm in points
    std::filesystem::remove_all(dir);
}

// --- calibration math on exact points ----------------------------------------------------------

std::vector<CalibrationView> projected_views(const CameraModel& cam, const GridTarget& t,
                                             const std::vector<Transform>& poses, double noise_px, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, noise_px);
    std::vector<CalibrationView> views;
    for (std::size_t v = 0; v < poses.size(); ++v) {
        CalibrationView view;
        view.name = "v" + std::to_string(v);
        for (int id = 0; id < t.size(); ++id) {
            const Eigen::Vector2d uv = cam.project(poses[v] * t.points_mm[static_cast<std::size_t>(id)]);
            if (uv.x() < 0 || uv.y() < 0 || uv.x() > cam.width - 1 || uv.y() > cam.height - 1) continue;
            view.ids.push_back(id);
            view.points_px.push_back(uv + Eigen::Vector2d(n(rng), n(rng)));
        }
        views.push_back(view);
    }
    return views;
}

TEST(Calibration, ZhangRecoversAPinholeCameraExactly) {
    CameraModel cam = simulated_calibration_camera();
    cam.distortion = {};
    const auto poses = sample_calibration_poses(cam, default_target(), 6, 7);
    std::vector<Eigen::Matrix3d> Hs;
    for (const auto& v : projected_views(cam, default_target(), poses, 0.0, 1)) {
        std::vector<Eigen::Vector2d> model;
        for (int id : v.ids) model.push_back(default_target().points_mm[static_cast<std::size_t>(id)].head<2>());
        Eigen::Matrix3d H;
        ASSERT_TRUE(fit_homography(model, v.points_px, H));
        Hs.push_back(H);
    }
    Eigen::Matrix3d K;
    ASSERT_TRUE(zhang_intrinsics(Hs, cam.width, cam.height, K));
    EXPECT_NEAR(K(0, 0), cam.fx, 1e-6);
    EXPECT_NEAR(K(1, 1), cam.fy, 1e-6);
    EXPECT_NEAR(K(0, 2), cam.cx, 1e-6);
    EXPECT_NEAR(K(1, 2), cam.cy, 1e-6);
}

TEST(Calibration, LevenbergMarquardtRecoversTheLensFromNoisyPoints) {
    const CameraModel cam = simulated_calibration_camera();
    const auto poses = sample_calibration_poses(cam, default_target(), 18, 3);
    const auto views = projected_views(cam, default_target(), poses, 0.02, 2);
    auto r = calibrate_camera(views, default_target(), cam.width, cam.height, CalibrationOptions{});
    ASSERT_TRUE(r) << r.message();
    EXPECT_EQ(r->initialisation, "Zhang's closed form");
    EXPECT_NEAR(r->camera.fx, cam.fx, 0.2);
    EXPECT_NEAR(r->camera.cx, cam.cx, 0.2);
    EXPECT_NEAR(r->camera.distortion[0], cam.distortion[0], 1e-3);
    EXPECT_NEAR(r->rms_px, 0.02 * std::sqrt(2.0), 0.005);  // |r| RMS of a 2-D Gaussian: σ√2
    EXPECT_EQ(r->outliers, 0);
    // The standard deviations describe the actual error (within 4σ).
    EXPECT_LT(std::abs(r->camera.fx - cam.fx), 4.0 * r->stddev[kFx] + 1e-9);
    EXPECT_LT(std::abs(r->camera.cy - cam.cy), 4.0 * r->stddev[kCy] + 1e-9);
    EXPECT_LT(std::abs(r->camera.distortion[1] - cam.distortion[1]), 4.0 * r->stddev[kK2] + 1e-9);
    EXPECT_TRUE(std::isnan(r->stddev[kP1]));  // held
    EXPECT_TRUE(r->warnings.empty()) << r->warnings.front();
}

TEST(Calibration, OutliersAreDroppedAndPoorCoverageIsWarnedAbout) {
    const CameraModel cam = simulated_calibration_camera();
    // Five views, all head-on at the image's middle: too few, no tilt, corners never seen.
    std::vector<Transform> poses;
    for (int k = 0; k < 5; ++k)
        poses.push_back(make_transform(rotation_from_pitch_yaw_roll({2.0 * k * kDeg, -1.5 * k * kDeg, 10.0 * k * kDeg}),
                                       Eigen::Vector3d(0, 0, 500.0 + 20 * k)));
    auto views = projected_views(cam, default_target(), poses, 0.02, 5);
    views[2].points_px[7] += Eigen::Vector2d(4.0, -3.0);  // a gross error
    auto r = calibrate_camera(views, default_target(), cam.width, cam.height, CalibrationOptions{});
    ASSERT_TRUE(r) << r.message();
    EXPECT_EQ(r->outliers, 1);
    EXPECT_EQ(r->views[2].outliers, 1);
    std::string all;
    for (const auto& w : r->warnings) all += w + "\n";
    EXPECT_NE(all.find("only 5 views"), std::string::npos) << all;
    EXPECT_NE(all.find("tilted by 20"), std::string::npos) << all;
    EXPECT_NE(all.find("top-left corner"), std::string::npos) << all;
}

TEST(Calibration, RefusesTooFewViews) {
    const CameraModel cam = simulated_calibration_camera();
    const auto views =
        projected_views(cam, default_target(), sample_calibration_poses(cam, default_target(), 2, 1), 0.0, 1);
    auto r = calibrate_camera(views, default_target(), cam.width, cam.height, CalibrationOptions{});
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("at least 3"), std::string::npos) << r.message();
}

// --- synthetic views: detection, numbering, the whole calibration ------------------------------

struct SyntheticViews {
    std::vector<ViewImage> images;
    std::vector<GridTruth> truths;
};

// The issue's fewest views (15–25). bench/bench_calib_opencv.cpp renders the same set.
constexpr int kSyntheticViews = 15;

// Rendered once for the suite (the expensive part): kSyntheticViews views, noise σ 2, blur
// 0.8 px, decoys in every fourth, plus one view of decoys without the grid.
const SyntheticViews& synthetic_views() {
    static const SyntheticViews views = [] {
        SyntheticViews out;
        const CameraModel cam = simulated_calibration_camera();
        GridRenderer renderer(cam, default_target());
        const int n = kSyntheticViews;
        const auto poses = sample_calibration_poses(cam, default_target(), n, 1);
        for (int k = 0; k <= n; ++k) {
            const GridScene s = calibration_test_scene(poses, k);
            ViewImage v{k < n ? "view" + std::to_string(k) : "no_grid", Image(cam.width, cam.height)};
            out.truths.push_back(renderer.render(s, v.image.mutable_view()));
            out.images.push_back(std::move(v));
        }
        return out;
    }();
    return views;
}

TEST(GridDetection, NumbersEveryCircleCorrectlyInPartialViewsAndAmongDecoys) {
    const auto& sv = synthetic_views();
    const CameraModel cam = simulated_calibration_camera();
    GridDetector detector(default_target(), cam.width, cam.height);
    CameraModel plain = cam;
    plain.distortion = {};
    int partial = 0, with_decoys = 0;
    for (std::size_t k = 0; k + 1 < sv.images.size(); ++k) {
        const GridDetection d = detector.detect(sv.images[k].image.view(), plain);
        ASSERT_TRUE(d.found) << sv.images[k].name << ": " << d.reason;
        const GridTruth& t = sv.truths[k];
        // Every circle wholly in view is found, and nothing is mis-numbered: a wrong id would be a
        // pitch (≥ 15 px) away from its truth.
        EXPECT_GE(static_cast<int>(d.points.size()), t.visible_count) << sv.images[k].name;
        for (const GridPoint& p : d.points)
            EXPECT_LT((p.centre_px - t.points_px[static_cast<std::size_t>(p.id)]).norm(), 0.25)
                << sv.images[k].name << " id " << p.id;
        partial += t.visible_count < default_target().size() ? 1 : 0;
        with_decoys += !t.decoys_px.empty() ? 1 : 0;
    }
    EXPECT_GE(partial, 5);      // the set exercises partial grids...
    EXPECT_GE(with_decoys, 3);  // ...and decoys
}

TEST(GridDetection, AViewWithoutTheGridIsRefused) {
    const auto& sv = synthetic_views();
    const CameraModel cam = simulated_calibration_camera();
    GridDetector detector(default_target(), cam.width, cam.height);
    const GridDetection none = detector.detect(sv.images.back().image.view(), cam);
    EXPECT_FALSE(none.found);
    EXPECT_FALSE(none.reason.empty());
    EXPECT_TRUE(none.points.empty());
}

// The grid head-on, then everything below row `keep_rows` painted over with the card's white:
// a strip of whole rows.
GridDetection detect_strip(int keep_rows, GridTruth& truth) {
    const CameraModel cam = simulated_calibration_camera();
    GridRenderer renderer(cam, default_target());
    GridScene s;
    s.T_camera_target = make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, 330.0));
    Image image(cam.width, cam.height);
    truth = renderer.render(s, image.mutable_view());
    const GridTarget& t = default_target();
    const double cut = 0.5 * (truth.points_px[static_cast<std::size_t>(t.id(keep_rows - 1, 4))].y() +
                              truth.points_px[static_cast<std::size_t>(t.id(keep_rows, 4))].y());
    for (int y = static_cast<int>(cut); y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) image.at(x, y) = 200;
    GridDetector detector(t, cam.width, cam.height);
    return detector.detect(image.view(), cam);
}

TEST(GridDetection, AStripWithoutAWholeBlockIsRefusedNotGuessed) {
    const int q = default_target().decode_block;
    GridTruth truth;
    const GridDetection d = detect_strip(q - 1, truth);
    EXPECT_FALSE(d.found);
    EXPECT_TRUE(d.points.empty());
    EXPECT_FALSE(d.reason.empty());
}

TEST(GridDetection, AStripOfOneBlockIsNumbered) {
    const int q = default_target().decode_block;
    GridTruth truth;
    const GridDetection d = detect_strip(q, truth);
    ASSERT_TRUE(d.found) << d.reason;
    EXPECT_EQ(static_cast<int>(d.points.size()), q * default_target().cols);
    for (const GridPoint& p : d.points) {
        EXPECT_LT(p.id, q * default_target().cols);
        EXPECT_LT((p.centre_px - truth.points_px[static_cast<std::size_t>(p.id)]).norm(), 0.25);
    }
}

TEST(Calibration, SyntheticViewsMeetTheIssuesAccuracy) {
    const auto& sv = synthetic_views();
    const CameraModel cam = simulated_calibration_camera();
    auto r = calibrate_images(sv.images, default_target(), CalibrationOptions{});
    ASSERT_TRUE(r) << r.message();
    ASSERT_EQ(r->reports.size(), sv.images.size());
    EXPECT_FALSE(r->reports.back().found);  // the view without the grid: reported, skipped
    EXPECT_FALSE(r->reports.back().reason.empty());
    for (std::size_t k = 0; k + 1 < r->reports.size(); ++k) EXPECT_TRUE(r->reports[k].found) << r->reports[k].reason;
    const CalibrationResult& c = r->result;
    EXPECT_EQ(c.views.size(), static_cast<std::size_t>(kSyntheticViews));
    // The numbers README.md quotes (the bars below are the issue's).
    std::printf(
        "fx error %.4f %%, fy error %.4f %%, cx error %+.3f px, cy error %+.3f px, k1 error %+.5f, "
        "k2 error %+.5f, RMS %.4f px\n",
        100.0 * (c.camera.fx / cam.fx - 1.0), 100.0 * (c.camera.fy / cam.fy - 1.0), c.camera.cx - cam.cx,
        c.camera.cy - cam.cy, c.camera.distortion[0] - cam.distortion[0], c.camera.distortion[1] - cam.distortion[1],
        c.rms_px);
    EXPECT_LT(std::abs(c.camera.fx / cam.fx - 1.0), 0.001);
    EXPECT_LT(std::abs(c.camera.fy / cam.fy - 1.0), 0.001);
    EXPECT_LT(std::abs(c.camera.cx - cam.cx), 0.5);
    EXPECT_LT(std::abs(c.camera.cy - cam.cy), 0.5);
    EXPECT_LT(std::abs(c.camera.distortion[0] - cam.distortion[0]), 0.005);
    EXPECT_LT(std::abs(c.camera.distortion[1] - cam.distortion[1]), 0.02);
    EXPECT_LE(c.rms_px, 0.05);
    for (const auto& v : c.views) EXPECT_LE(v.rms_px, 0.08) << v.name;
    EXPECT_EQ(c.outliers, 0);
}

// --- files ----------------------------------------------------------------------------------

TEST(CameraFile, TomlLoadsThroughTeleaidsConfigReader) {
    const CameraModel cam = simulated_calibration_camera();
    auto cfg = parse_config(camera_toml(cam, "a comment\non two lines"), "camera.toml");
    ASSERT_TRUE(cfg) << cfg.message();
    EXPECT_EQ(cfg->camera.width, cam.width);
    EXPECT_DOUBLE_EQ(cfg->camera.fx, cam.fx);
    EXPECT_DOUBLE_EQ(cfg->camera.cy, cam.cy);
    for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(cfg->camera.distortion[k], cam.distortion[k]);
}

TEST(CameraFile, YamlRoundTripAndOpenCvForm) {
    CameraModel cam = simulated_calibration_camera();
    cam.distortion = {-0.25, 0.08, 1e-4, -2e-4, 0.01};
    auto back = parse_camera_yaml(camera_yaml(cam), "c.yaml");
    ASSERT_TRUE(back) << back.message();
    EXPECT_EQ(back->width, 640);
    EXPECT_EQ(back->height, 480);
    EXPECT_DOUBLE_EQ(back->fx, cam.fx);
    EXPECT_DOUBLE_EQ(back->cx, cam.cx);
    for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(back->distortion[k], cam.distortion[k]);

    const std::string opencv =
        "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
        "   dt: d\n   data: [ 9.1e+02, 0., 6.4e+02, 0., 9.0e+02,\n       3.6e+02, 0., 0., 1. ]\n"
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.3, 0.1, 0., 0., 0. "
        "]\n";
    auto cv = parse_camera_yaml(opencv, "cv.yaml");
    ASSERT_TRUE(cv) << cv.message();
    EXPECT_EQ(cv->width, 1280);
    EXPECT_DOUBLE_EQ(cv->fy, 900.0);
    EXPECT_DOUBLE_EQ(cv->cy, 360.0);
    EXPECT_DOUBLE_EQ(cv->distortion[0], -0.3);

    auto rational = parse_camera_yaml(
        "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [1, 0, 1, 0, 1, 1, 0, 0, 1]\n"
        "distortion_model: rational_polynomial\n",
        "r.yaml");
    ASSERT_FALSE(rational);
    EXPECT_NE(rational.message().find("plumb_bob"), std::string::npos);
    auto bad = parse_camera_yaml(
        "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [1, 0, 1, 0, x, 1, 0, 0, 1]\n", "b.yaml");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.message().find("b.yaml:4"), std::string::npos) << bad.message();
}

TEST(CameraFile, ANegativeFocalLengthIsReportedAsSuch) {
    auto neg = parse_camera_yaml(
        "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [-500, 0, 320, 0, 500, 240, 0, 0, 1]\n",
        "n.yaml");
    ASSERT_FALSE(neg);
    EXPECT_EQ(neg.message().rfind("n.yaml:", 0), 0u) << neg.message();
    EXPECT_NE(neg.message().find("focal lengths must be positive"), std::string::npos) << neg.message();
    EXPECT_EQ(neg.message().find("skew"), std::string::npos) << neg.message();
    // A real skew is still named as one.
    auto skew = parse_camera_yaml(
        "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [500, 3, 320, 0, 500, 240, 0, 0, 1]\n", "s.yaml");
    ASSERT_FALSE(skew);
    EXPECT_NE(skew.message().find("skew is not supported"), std::string::npos) << skew.message();
}

TEST(CameraFile, AtomicWriteLeavesNoTemporary) {
    const std::string dir = temp_dir("atomic");
    ASSERT_TRUE(write_file_atomically(dir + "/camera.toml", "[camera]\n"));
    ASSERT_TRUE(write_file_atomically(dir + "/camera.toml", camera_toml(simulated_calibration_camera())));
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
    EXPECT_EQ(files, 1);
    auto cfg = load_config(dir + "/camera.toml");
    ASSERT_TRUE(cfg) << cfg.message();
    EXPECT_DOUBLE_EQ(cfg->camera.fx, 580.0);
    EXPECT_FALSE(write_file_atomically(dir + "/no/such/dir/camera.toml", "x"));
    std::filesystem::remove_all(dir);
}

// --- the command line -------------------------------------------------------------------------

int run(const std::string& args) {
    return std::system((std::string(TELEAID_BINARY) + " calibrate " + args + " > /dev/null 2>&1").c_str());
}

TEST(CalibrateCli, MakesATargetAndConvertsYaml) {
    const std::string dir = temp_dir("cli");
    ASSERT_EQ(run("--make-target --out " + dir + " --rows 5 --cols 6 --pitch-mm 25 --dpi 150"), 0);
    auto t = load_grid_target(dir + "/target.toml");
    ASSERT_TRUE(t) << t.message();
    EXPECT_EQ(t->rows, 5);
    EXPECT_EQ(t->cols, 6);
    EXPECT_TRUE(std::filesystem::exists(dir + "/target.png"));
    EXPECT_TRUE(std::filesystem::exists(dir + "/target.pdf"));

    {
        std::ofstream y(dir + "/in.yaml");
        y << camera_yaml(simulated_calibration_camera());
    }
    ASSERT_EQ(run("--import-yaml " + dir + "/in.yaml --out " + dir + "/camera.toml"), 0);
    auto cfg = load_config(dir + "/camera.toml");
    ASSERT_TRUE(cfg) << cfg.message();
    EXPECT_DOUBLE_EQ(cfg->camera.fx, 580.0);
    EXPECT_DOUBLE_EQ(cfg->camera.distortion[1], 0.08);
    ASSERT_EQ(run("--export-yaml " + dir + "/out.yaml --config " + dir + "/camera.toml"), 0);
    auto y = load_camera_yaml(dir + "/out.yaml");
    ASSERT_TRUE(y) << y.message();
    EXPECT_DOUBLE_EQ(y->cy, 236.8);
    EXPECT_NE(run("--target " + dir + "/missing.toml --out " + dir + "/c.toml x.pgm"), 0);
    std::filesystem::remove_all(dir);
}

TEST(CalibrateCli, CalibratesFromAY4mRecording) {
    const std::string dir = temp_dir("y4m");
    ASSERT_EQ(run("--simulate 6 --empty-views 1 --supersample 4 --out " + dir), 0);
    {
        auto writer = Y4mWriter::create(dir + "/views.y4m", 640, 480, 30, 1);
        ASSERT_TRUE(writer) << writer.message();
        for (int k = 0; k < 7; ++k) {
            char name[32];
            std::snprintf(name, sizeof name, "/view_%02d.pgm", k);
            auto image = read_pgm(dir + name);
            ASSERT_TRUE(image) << image.message();
            ASSERT_TRUE((*writer)->write_frame(image->view()));
        }
        ASSERT_TRUE((*writer)->close());
    }
    ASSERT_EQ(run("--target " + dir + "/target.toml --out " + dir + "/camera.toml --rounds 1 --report " + dir +
                  "/report.json " + dir + "/views.y4m"),
              0);
    auto cfg = load_config(dir + "/camera.toml");
    ASSERT_TRUE(cfg) << cfg.message();
    EXPECT_NEAR(cfg->camera.fx, 580.0, 2.0);
    EXPECT_NEAR(cfg->camera.distortion[0], -0.25, 0.01);
    std::ifstream report(dir + "/report.json");
    std::string json((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    EXPECT_NE(json.find("views.y4m#6\", \"found\": false"), std::string::npos) << json.substr(0, 400);
    EXPECT_NE(json.find("\"warnings\": [\"only 6 views"), std::string::npos);
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace teleaid
