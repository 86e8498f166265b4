// Camera calibration from views of a planar target (paper §4.4 used Tsai's method; teleaid uses
// Zhang's): homographies give the intrinsics in closed form, then Levenberg–Marquardt refines
// fx, fy, cx, cy, k1, k2 (p1, p2, k3 on request) and every view's pose on the reprojection error
// of the circle centres in the distorted image. The centres come from the CCC estimator, which
// returns the true projected centre (not the area centroid), so no centre bias is modelled.
// The normal equations are solved by the Schur complement on the intrinsics (each view's pose
// block is 6×6); its inverse at the solution, times the residual variance, is the intrinsics'
// covariance.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "teleaid/calib/grid_target.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// One view's numbered circle centres (distorted image).
struct CalibrationView {
    std::string name;
    std::vector<int> ids;
    std::vector<Eigen::Vector2d> points_px;
};

struct CalibrationOptions {
    bool tangential = false;  // estimate p1, p2 (else held at 0)
    bool k3 = false;          // estimate k3 (else held at 0)
    int max_iterations = 200;
    // Points whose residual exceeds max(outlier_min_px, outlier_sigmas × robust σ) are dropped
    // and the fit repeated (at most three times).
    double outlier_min_px = 0.5;
    double outlier_sigmas = 6.0;
    int min_points_per_view = 8;
    // Coverage warnings: fewer views than this.
    int recommended_views = 10;
};

// Parameter order of the standard deviations and the free mask.
enum CalibParam { kFx, kFy, kCx, kCy, kK1, kK2, kP1, kP2, kK3, kCalibParams };
inline constexpr const char* kCalibParamNames[kCalibParams] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};

struct CalibrationViewResult {
    std::string name;
    Transform T_camera_target = Transform::Identity();
    double rms_px = 0.0;
    int points = 0;
    int outliers = 0;
    double tilt_deg = 0.0;  // angle between the target's normal and the optical axis
};

struct CalibrationResult {
    CameraModel camera;
    double rms_px = 0.0;  // sqrt(mean over points of |residual|²), like OpenCV's calibrateCamera
    int points = 0;
    int outliers = 0;
    std::vector<CalibrationViewResult> views;
    std::array<double, kCalibParams> stddev{};  // NaN for parameters held fixed
    std::array<bool, kCalibParams> free{};
    std::string initialisation;  // how the intrinsics were started
    int iterations = 0;
    std::vector<std::string> warnings;
};

// Calibrates from `views` (at least three with min_points_per_view points each). With `initial`,
// the intrinsics start there instead of Zhang's closed form (a second round on re-measured
// centres). Errors say what is missing.
Result<CalibrationResult> calibrate_camera(const std::vector<CalibrationView>& views, const GridTarget& target,
                                           int width, int height, const CalibrationOptions& options,
                                           const CameraModel* initial = nullptr);

// Zhang's closed form: intrinsics (no skew) from plane-to-image homographies; false when the
// homographies do not determine a camera (then `out` is untouched).
bool zhang_intrinsics(const std::vector<Eigen::Matrix3d>& homographies, int width, int height, Eigen::Matrix3d& K);

// Normalised DLT homography mapping model (X, Y) to image (u, v), any number ≥ 4 of points.
bool fit_homography(const std::vector<Eigen::Vector2d>& model, const std::vector<Eigen::Vector2d>& image,
                    Eigen::Matrix3d& H);

}  // namespace teleaid
