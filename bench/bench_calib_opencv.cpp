// Side by side with OpenCV's calibrateCamera (issue 8): synthetic views of the circle grid
// (teleaid's renderer: noise σ 2, blur 0.8 px, the camera fx 580, k1 −0.25, k2 0.08),
// the grid detected and numbered by teleaid's GridDetector, calibrated by teleaid, and the SAME
// detected points (the final round's, per view) given to cv::calibrateCamera. Both minimise the
// same reprojection error over the same model, so they must land on the same parameters: any
// difference beyond the parameters' standard deviations is a bug in one of them.
//
// Two models: teleaid's default (fx fy cx cy k1 k2; p1 p2 k3 held at 0) and with tangential
// terms (k1 k2 p1 p2; k3 held at 0). Also prints teleaid's accuracy against the truth and the
// issue's bars. Exit 1 when a parameter differs by more than `--max-diff-sd` (default 1, the
// issue's "equal within their standard deviations") times the larger of the two standard
// deviations, when the two sets of standard deviations disagree beyond OpenCV's known
// convention, or when a bar is missed.
//
// Built only where Debian's libopencv-dev is found (CMakeLists.txt); teleaid never links OpenCV.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "teleaid/calib/calibrate_images.hpp"
#include "teleaid/calib/calibration.hpp"
#include "teleaid/calib/grid_renderer.hpp"
#include "teleaid/calib/grid_target.hpp"

namespace {

using namespace teleaid;

// The views of tests/test_calibrate.cpp's synthetic_views(): `count` grid views (decoys in
// every fourth), then one view of decoys without the grid (it must be reported and skipped).
std::vector<ViewImage> render_views(const CameraModel& cam, const GridTarget& target, int count, std::uint64_t seed) {
    GridRenderer renderer(cam, target);
    const auto poses = sample_calibration_poses(cam, target, count, seed);
    std::vector<ViewImage> out;
    for (int k = 0; k <= count; ++k) {
        const GridScene s = calibration_test_scene(poses, k);
        ViewImage v{k < count ? "view" + std::to_string(k) : "no_grid", Image(cam.width, cam.height)};
        renderer.render(s, v.image.mutable_view());
        out.push_back(std::move(v));
    }
    return out;
}

struct OpenCvResult {
    std::array<double, kCalibParams> value{};
    std::array<double, kCalibParams> stddev{};
    double rms_px = 0.0;
};

// cv::calibrateCamera on exactly `views`' points. Its sd ordering starts fx fy cx cy k1 k2 p1 p2
// k3, teleaid's CalibParam order.
OpenCvResult opencv_calibrate(const std::vector<CalibrationView>& views, const GridTarget& target, int width,
                              int height, bool tangential) {
    std::vector<std::vector<cv::Point3f>> object_mm;
    std::vector<std::vector<cv::Point2f>> image_px;
    for (const CalibrationView& v : views) {
        auto& obj = object_mm.emplace_back();
        auto& img = image_px.emplace_back();
        for (std::size_t i = 0; i < v.ids.size(); ++i) {
            const Eigen::Vector3d& P = target.points_mm[static_cast<std::size_t>(v.ids[i])];
            // calibrateCamera takes float points only; at 640 px a float keeps 4e-5 px, far
            // below the centres' noise.
            obj.emplace_back(static_cast<float>(P.x()), static_cast<float>(P.y()), static_cast<float>(P.z()));
            img.emplace_back(static_cast<float>(v.points_px[i].x()), static_cast<float>(v.points_px[i].y()));
        }
    }
    int flags = cv::CALIB_FIX_K3;
    if (!tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
    cv::Mat K, D, sd_intrinsics, sd_extrinsics, per_view_rms;
    std::vector<cv::Mat> rvecs, tvecs;
    // More iterations than the default 30 so that both solvers are converged, and what remains is
    // the estimators' difference, not a stopping rule's.
    const cv::TermCriteria stop(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 500, DBL_EPSILON);
    OpenCvResult r;
    r.rms_px = cv::calibrateCamera(object_mm, image_px, cv::Size(width, height), K, D, rvecs, tvecs, sd_intrinsics,
                                   sd_extrinsics, per_view_rms, flags, stop);
    r.value = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2), D.at<double>(0),
               D.at<double>(1),    D.at<double>(2),    D.at<double>(3),    D.at<double>(4)};
    for (int p = 0; p < kCalibParams; ++p) r.stddev[static_cast<std::size_t>(p)] = sd_intrinsics.at<double>(p);
    return r;
}

std::array<double, kCalibParams> params_of(const CameraModel& c) {
    return {c.fx,           c.fy, c.cx, c.cy, c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3],
            c.distortion[4]};
}

struct Comparison {
    double worst_diff_sd = 0.0;  // the largest |teleaid − OpenCV| / max(sd) over the free parameters
    bool sd_explained = true;    // every sd ratio is one of the two OpenCV σ² conventions
};

// Prints the table for one model.
Comparison compare(const char* model, const CalibrationResult& t, const OpenCvResult& o, const CameraModel& truth) {
    const auto tv = params_of(t.camera), truth_v = params_of(truth);
    std::printf("\n%s: %d points in %zu views\n", model, t.points, t.views.size());
    std::printf("| parameter | truth | teleaid ± sd | OpenCV ± sd | difference | in sd | sd ratio |\n");
    std::printf("|---|---|---|---|---|---|---|\n");
    // OpenCV before 4.8 estimates σ² as SSR / (N − p) with N the point count, not the residual
    // count 2N (opencv/opencv#19803, fixed by #22992); teleaid divides by 2N − p. Both share the
    // same J^T J, so their sd differ by exactly sqrt((N − p) / (2N − p)) there, by 1 after.
    int free_params = 6 * static_cast<int>(t.views.size());
    for (bool f : t.free) free_params += f ? 1 : 0;
    const double n = t.points, old_ratio = std::sqrt((n - free_params) / (2.0 * n - free_params));
    Comparison out;
    for (int p = 0; p < kCalibParams; ++p) {
        const auto i = static_cast<std::size_t>(p);
        if (!t.free[i]) continue;  // held fixed in both
        const double diff = tv[i] - o.value[i], sd = std::max(t.stddev[i], o.stddev[i]);
        const double in_sd = std::abs(diff) / sd, ratio = t.stddev[i] / o.stddev[i];
        out.worst_diff_sd = std::max(out.worst_diff_sd, std::isfinite(in_sd) ? in_sd : 1e9);
        // 2 %: the two solvers stop at slightly different points, and J^T J is taken there.
        out.sd_explained =
            out.sd_explained && (std::abs(ratio - 1.0) < 0.02 || std::abs(ratio / old_ratio - 1.0) < 0.02);
        const bool px = p <= kCy;  // pixels: 3 decimals; distortion: 5
        std::printf(px ? "| %s | %.3f | %.4f ± %.4f | %.4f ± %.4f | %+.2e | %.3f | %.3f |\n"
                       : "| %s | %.5f | %.6f ± %.6f | %.6f ± %.6f | %+.2e | %.3f | %.3f |\n",
                    kCalibParamNames[p], truth_v[i], tv[i], t.stddev[i], o.value[i], o.stddev[i], diff, in_sd, ratio);
    }
    std::printf("| RMS px | | %.5f | %.5f | %+.2e | | |\n", t.rms_px, o.rms_px, t.rms_px - o.rms_px);
    if (t.outliers > 0) std::printf("note: teleaid dropped %d outlier(s) that OpenCV was given\n", t.outliers);
    std::printf(
        "sd ratio teleaid/OpenCV: 1 with OpenCV >= 4.8's sigma^2 = SSR/(2N - p), %.3f with the older "
        "SSR/(N - p) (N = %d points, p = %d parameters)\n",
        old_ratio, t.points, free_params);
    return out;
}

int usage() {
    std::fprintf(stderr,
                 "usage: bench_calib_opencv [--views N (15..25, 20)] [--seed S (1)] [--max-diff-sd K (1)]\n"
                 "  renders N views + 1 without the grid, calibrates with teleaid and with OpenCV on the same\n"
                 "  detected points; exit 1 if a parameter differs by more than K x max(sd) or a bar is missed\n");
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    int views = 20;
    std::uint64_t seed = 1;
    double max_diff_sd = 1.0;
    for (int a = 1; a < argc; ++a) {
        const bool has_value = a + 1 < argc;
        if (!std::strcmp(argv[a], "--views") && has_value)
            views = std::atoi(argv[++a]);
        else if (!std::strcmp(argv[a], "--seed") && has_value)
            seed = std::strtoull(argv[++a], nullptr, 10);
        else if (!std::strcmp(argv[a], "--max-diff-sd") && has_value)
            max_diff_sd = std::atof(argv[++a]);
        else
            return usage();
    }
    if (views < 3 || views > 100 || !(max_diff_sd > 0.0)) return usage();
    cv::setNumThreads(1);  // a shared 2-core machine; and the numbers do not depend on threads

    const CameraModel truth = simulated_calibration_camera();
    auto target = make_grid_target(7, 9, 20.0);
    if (!target) {
        std::fprintf(stderr, "%s\n", target.message().c_str());
        return 1;
    }
    for (const Eigen::Vector3d& P : target->points_mm)
        if (P.z() != 0.0) {  // calibrateCamera initialises from homographies only for z = 0
            std::fprintf(stderr, "the target is not planar at z = 0\n");
            return 1;
        }
    std::printf(
        "teleaid vs OpenCV %s calibrateCamera: %d views (+1 without the grid), noise sigma 2, blur 0.8 px, "
        "%dx%d, pose seed %llu\n",
        CV_VERSION, views, truth.width, truth.height, static_cast<unsigned long long>(seed));
    const auto images = render_views(truth, *target, views, seed);

    auto ic = calibrate_images(images, *target, CalibrationOptions{});
    if (!ic) {
        std::fprintf(stderr, "teleaid: %s\n", ic.message().c_str());
        return 1;
    }
    int found = 0;
    for (const ViewReport& r : ic->reports) {
        found += r.found ? 1 : 0;
        if (!r.found) std::printf("%s: skipped (%s)\n", r.name.c_str(), r.reason.c_str());
    }
    std::printf("grid found in %d of %zu images, %d rounds\n", found, images.size(), ic->rounds);

    // Model 1: teleaid's default, exactly what `teleaid calibrate` writes.
    const CalibrationResult& radial = ic->result;
    const OpenCvResult cv_radial = opencv_calibrate(ic->views, *target, truth.width, truth.height, false);
    // Model 2: with p1, p2, on the same points (teleaid from Zhang's closed form again).
    CalibrationOptions tangential_options;
    tangential_options.tangential = true;
    auto tangential = calibrate_camera(ic->views, *target, truth.width, truth.height, tangential_options);
    if (!tangential) {
        std::fprintf(stderr, "teleaid (tangential): %s\n", tangential.message().c_str());
        return 1;
    }
    const OpenCvResult cv_tangential = opencv_calibrate(ic->views, *target, truth.width, truth.height, true);

    const Comparison a = compare("k1 k2 (p1 p2 k3 fixed at 0: teleaid's default)", radial, cv_radial, truth);
    const Comparison b = compare("k1 k2 p1 p2 (k3 fixed at 0: --tangential)", *tangential, cv_tangential, truth);
    const double worst = std::max(a.worst_diff_sd, b.worst_diff_sd);
    const bool sd_explained = a.sd_explained && b.sd_explained;

    // The bars, on teleaid's default model.
    const CameraModel& c = radial.camera;
    const double fx_err_pct = 100.0 * std::abs(c.fx / truth.fx - 1.0),
                 fy_err_pct = 100.0 * std::abs(c.fy / truth.fy - 1.0);
    const double pp_err_px = std::hypot(c.cx - truth.cx, c.cy - truth.cy);
    const double k1_err = std::abs(c.distortion[0] - truth.distortion[0]);
    const bool bars =
        fx_err_pct <= 0.1 && fy_err_pct <= 0.1 && pp_err_px <= 0.5 && k1_err <= 0.005 && radial.rms_px <= 0.05;
    std::printf(
        "\nteleaid against the truth (issue 8's bars):\n"
        "| measure | teleaid | bar |\n|---|---|---|\n"
        "| fx error | %.4f %% | 0.1 %% |\n| fy error | %.4f %% | 0.1 %% |\n"
        "| principal point error | %.3f px (cx %+.3f, cy %+.3f) | 0.5 px |\n"
        "| k1 error | %.5f | 0.005 |\n| k2 error | %.5f | |\n| RMS reprojection | %.4f px | 0.05 px |\n",
        fx_err_pct, fy_err_pct, pp_err_px, c.cx - truth.cx, c.cy - truth.cy, k1_err,
        std::abs(c.distortion[1] - truth.distortion[1]), radial.rms_px);

    const bool same = worst <= max_diff_sd;
    std::printf("\nlargest teleaid - OpenCV difference: %.4f sd (allowed %.2f): %s; sd ratios %s; issue's bars: %s\n",
                worst, max_diff_sd, same ? "same" : "DIFFERENT", sd_explained ? "as expected" : "UNEXPLAINED",
                bars ? "met" : "MISSED");
    return same && sd_explained && bars ? 0 : 1;
}
