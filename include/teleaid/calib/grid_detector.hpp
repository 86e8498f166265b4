// Finds and numbers the calibration grid in one view. The stages are the pose detector's
// (threshold → components → CCCs with the same sub-pixel, bias-corrected centre: both ring
// boundaries undistorted through the current camera model and fitted with conics whose common
// centre is the projected circle centre), then:
//   1. kind: each CCC's measured (outer/inner)² picks the nearest of the target's ring ratios;
//   2. seed: a CCC with four neighbours at the grid's spacing, 90° apart once the neighbourhood
//      is un-sheared by the CCC's own ellipse (a circle's image gives the local affine map);
//   3. growth: every empty lattice cell next to numbered ones is predicted by a homography (or
//      affine map) fitted to the numbered cells around it, and takes the one CCC within 0.3 of
//      the local spacing whose size fits;
//   4. numbering: the lattice is placed on the grid by the kinds (count_placements); only a
//      unique placement is accepted, and only when the view holds a whole decode block, so that
//      uniqueness is guaranteed by the target's layout, not by luck.
// A view where any step fails is reported with the reason and gives no points.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "teleaid/calib/grid_target.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/ccc.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/detector_params.hpp"
#include "teleaid/vision/threshold.hpp"

namespace teleaid {

struct GridDetectorParams {
    ThresholdParams threshold;
    ComponentParams components;
    CccParams ccc = default_ccc_params();
    // A predicted cell takes a CCC within this fraction of the local grid spacing.
    double cell_tolerance = 0.3;
    // Seed neighbours: spacing within this fraction of the expected pitch / radius ratio.
    double seed_spacing_tolerance = 0.3;
    double seed_angle_tolerance_deg = 20.0;
    // Neighbouring circles' apparent radii agree within this factor.
    double max_size_ratio = 1.5;
    // Fewer numbered circles than this: the view is refused.
    int min_points = 12;
    int max_seeds = 16;  // seeds tried per view

    static CccParams default_ccc_params();
};

struct GridPoint {
    int id = -1;                                          // row · cols + col
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // projected centre, distorted image
    bool concentric = false;  // centre from both boundaries (else: outer ellipse; not for calibration)
    int kind = -1;            // measured kind (−1: not measured)
    double radius_px = 0.0;   // apparent outer radius
};

struct GridDetection {
    bool found = false;
    std::string reason;             // why not found
    std::vector<GridPoint> points;  // when found: in id order
    int cccs_seen = 0;              // CCCs in the whole image
    int lattice_cells = 0;          // CCCs the growth put on the lattice
    int placements = 0;             // how many placements fit the kinds (1 when found)
};

// Owns the stage buffers for one image size. Not thread-safe.
class GridDetector {
public:
    GridDetector(const GridTarget& target, int width, int height, const GridDetectorParams& params = {});
    // `camera` undistorts the ring boundaries for the centre estimate; with no distortion the
    // centres are the distorted image's conic centres (the first calibration round).
    GridDetection detect(ImageView image, const CameraModel& camera);
    const GridTarget& target() const { return target_; }

private:
    GridTarget target_;
    GridDetectorParams params_;
    TargetModel ccc_model_;  // what the CCC extractor checks: the kinds' mean ratio
    AdaptiveThreshold threshold_;
    ConnectedComponents components_;
    CccExtractor extractor_;
    int width_ = 0, height_ = 0;  // the largest image the buffers take
};

}  // namespace teleaid
