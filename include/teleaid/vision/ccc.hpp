// CCC extraction (paper §4.1): a dark ring whose centroid coincides with that of the bright
// region inside it. Candidates come from the components by the paper's rule (with a tolerance
// scaled by size, the model's area ratio and ellipse shape checks); each is then refined to an
// unbiased sub-pixel centre: both boundaries are located on rays at the mid grey level, undistorted,
// fitted with ellipses, and the projected circle centre is recovered from the two concentric
// conics — not the area centroid, which perspective moves by up to ~2 px at 18 cm and 60°.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/detector_params.hpp"
#include "teleaid/vision/ellipse_fit.hpp"

namespace teleaid {

struct Ccc {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // projected circle centre, distorted image
    // The same point in ideal (undistorted pinhole) pixel coordinates: fx·x + cx, fy·y + cy.
    Eigen::Vector2d centre_ideal_px = Eigen::Vector2d::Zero();
    Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // area centroid of ring + hole
    EllipseParams outer;  // fitted outer boundary, ideal pixel coordinates
    EllipseParams inner;  // fitted inner boundary (when `concentric`)
    double ratio_sq = 0.0;  // measured (outer / inner diameter)²; 0 when not concentric-fitted
    double dark_level = 0.0, bright_level = 0.0;
    // True when the centre comes from both boundaries; false: from the outer ellipse alone (a
    // hole too small to fit), whose perspective bias is negligible at that size.
    bool concentric = false;
    std::uint32_t ring_component = 0, hole_component = 0;
};

// Owns the scratch for candidate search and refinement; configure once, extract per frame with no
// allocation. Not thread-safe.
class CccExtractor {
public:
    void configure(const CccParams& params, int max_candidates_hint = 0);
    void set_params(const CccParams& params) { params_ = params; }

    // Finds the CCCs among `components` (labelled over `image` cropped at `origin`: component
    // coordinates + origin = `image` coordinates). `image` is the full frame, used for sub-pixel
    // refinement. Returns the CCCs found, largest first; valid until the next extract().
    std::span<const Ccc> extract(ImageView image, const ConnectedComponents& components, Eigen::Vector2i origin,
                                 const CameraModel& camera, const TargetModel& target, const ComponentParams& cparams);

    // Counters of the last extract(), for diagnostics.
    struct Stats {
        int rings_considered = 0;
        int paper_rule_candidates = 0;
        int refined = 0;
        // Why candidates were refused: the paper's rule and shape checks, then refinement.
        int rejected_centroid = 0, rejected_area_ratio = 0, rejected_shape = 0;
        int rejected_levels = 0, rejected_edges = 0, rejected_fit = 0, rejected_concentric = 0, rejected_centre = 0;
    };
    const Stats& stats() const { return stats_; }

private:
    bool refine(ImageView image, const Component& ring, const Component& hole, const CameraModel& camera,
                const TargetModel& target, Ccc& out);
    bool refine_impl(ImageView image, const Component& ring, const Component& hole, const CameraModel& camera,
                     const TargetModel& target, Ccc& out, int*& reject_counter);

    CccParams params_;
    std::vector<Ccc> cccs_;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> candidates_;
    std::vector<Eigen::Vector2d> inner_points_, outer_points_;
    std::vector<float> profile_;
    std::vector<Eigen::Vector2d> directions_;  // unit ray directions
    Stats stats_;
};

// Bilinear sample at (u, v) (pixel centres at integers), clamped to the image.
float sample_bilinear(ImageView image, double u, double v);

}  // namespace teleaid
