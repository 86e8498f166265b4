// The synthetic camera for calibration: renders the circle grid (calib/grid_target.hpp) on its
// white card physically — each pixel is the mean over its area (N×N samples where an edge
// passes), perspective, plumb_bob distortion, Gaussian defocus, gain/offset, shading, sensor
// noise — with decoy rings on the panel around the card, and returns the exact truth.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "teleaid/calib/grid_target.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/sim/render_kernel.hpp"

namespace teleaid {

struct GridScene {
    Transform T_camera_target = Transform::Identity();
    double white_level = 210.0;    // grey level of the white card under full light
    double black_level = 12.0;     // what the sensor adds
    double contrast = 0.92;        // ring reflectance = 1 − contrast
    double shading = 0.0;          // reflectance × (1 + shading · a ramp −1..1 across the image)
    double shading_dir = 0.0;      // radians
    double noise_sigma = 2.0;      // grey levels, Gaussian, after blur
    double blur_sigma_px = 0.8;    // defocus, Gaussian σ
    double card_margin_mm = -1.0;  // white card beyond the outer circle centres; < 0: one pitch
    double panel_level = 0.45;     // reflectance of the panel around the card
    // Rings of the grid's kinds and size on white squares on the panel around the card: CCCs
    // that belong to no grid.
    int decoys = 0;
    bool grid_present = true;  // false: the panel and the decoys only
    int supersample = 8;       // N×N samples per pixel near edges
    std::uint64_t seed = 1;
};

struct GridTruth {
    Transform T_camera_target = Transform::Identity();
    std::vector<Eigen::Vector2d> points_px;  // per circle id: distort(project(centre))
    // The circle's outer edge lies wholly inside the image (1 px in) and in front of the camera.
    std::vector<std::uint8_t> visible;
    int visible_count = 0;
    std::vector<Eigen::Vector2d> decoys_px;  // decoy centres, distorted image
};

// Owns the per-pixel rays and the scratch for one camera; render many views without allocating
// (after the first). Not thread-safe.
class GridRenderer {
public:
    GridRenderer(const CameraModel& camera, const GridTarget& target);
    // Renders into `out` (camera.width × camera.height).
    GridTruth render(const GridScene& scene, MutableImageView out);
    GridTruth truth(const GridScene& scene) const;
    const CameraModel& camera() const { return camera_; }

private:
    CameraModel camera_;
    GridTarget target_;
    PixelRays rays_;
    std::vector<float> radiance_, scratch_;
    std::vector<double> corner_plane_;  // two rows of pixel-corner plane points
};

// `count` views for a calibration: the grid's centre placed in turn at the middle, the corners
// and the edges of the image (those views show part of the grid), 230–420 mm away, tilted
// 15–45° about axes that turn from view to view, any roll. Deterministic for a seed.
std::vector<Transform> sample_calibration_poses(const CameraModel& camera, const GridTarget& target, int count,
                                                std::uint64_t seed);

// The camera of the synthetic calibration views (issue 8: fx 580, k1 −0.25, k2 0.08; fy and the
// principal point off the obvious values, so that nothing comes out right by accident).
CameraModel simulated_calibration_camera();

// View k of issue 8's synthetic set of `poses.size()` views: noise σ 2, blur 0.8 px, decoys in
// every fourth; k == poses.size() is one more view of decoys without the grid (to be reported
// and skipped). The calibration test and bench_calib_opencv render the same set from it.
GridScene calibration_test_scene(const std::vector<Transform>& poses, int k);

}  // namespace teleaid
