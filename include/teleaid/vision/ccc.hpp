// CCC extraction (paper §4.1): a dark ring whose centroid coincides with that of the bright
// region inside it. Candidates come from the components by the paper's rule (with a tolerance
// scaled by size, the model's area ratio and ellipse shape checks); each is then refined to an
// unbiased sub-pixel centre: both boundaries are located on rays at the mid grey level, undistorted,
// fitted with ellipses, and the projected circle centre is recovered from the two concentric
// conics — not the area centroid, which perspective moves by up to ~2 px at 18 cm and 60°.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/deadline.hpp"
#include "teleaid/vision/detector_params.hpp"
#include "teleaid/vision/ellipse_fit.hpp"

namespace teleaid {

// Where the rays of one refinement, cast from `origin_px`, crossed the ring's two boundaries
// (distorted pixels, so the lens needs no model here). The next frame's refinement starts from
// it, moved by the predicted motion, instead of from a connected-component search (TRACK).
struct RingProfile {
    static constexpr int kMaxRays = CccParams::kMaxProfileRays;
    Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();
    int rays = 0;                                        // 0: no profile (more rays than kMaxRays, or not refined)
    std::array<float, kMaxRays> inner_px{}, outer_px{};  // distance along ray k; < 0: not found
    float dark_level = 0.0f, bright_inner_level = 0.0f, bright_outer_level = 0.0f;
};

struct Ccc {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // projected circle centre, distorted image
    // The same point in ideal (undistorted pinhole) pixel coordinates: fx·x + cx, fy·y + cy.
    Eigen::Vector2d centre_ideal_px = Eigen::Vector2d::Zero();
    Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // area centroid of ring + hole
    EllipseParams outer;                                    // fitted outer boundary, ideal pixel coordinates
    EllipseParams inner;                                    // fitted inner boundary (when `concentric`)
    double ratio_sq = 0.0;  // measured (outer / inner diameter)²; 0 when not concentric-fitted
    double dark_level = 0.0, bright_level = 0.0;
    // True when the centre comes from both boundaries; false: from the outer ellipse alone (a
    // hole too small to fit), whose perspective bias is negligible at that size.
    bool concentric = false;
    // Measured by point symmetry (blurred_ccc.hpp), a smeared or blurred ring: the ellipses are
    // the sharp ring's, moved to the centre.
    bool from_symmetry = false;
    Eigen::Vector2d streak_px = Eigen::Vector2d::Zero();  // motion over the exposure, ± (symmetry only)
    std::uint32_t ring_component = 0, hole_component = 0;
    RingProfile profile;
};

// The CCC's apparent size, from its outer ellipse (ideal pixels): the radius of the circle of the
// same area, √(a·b), and that area, π·a·b.
inline double ring_radius_px(const Ccc& c) { return std::sqrt(c.outer.semi_major * c.outer.semi_minor); }
inline double ring_area_px2(const Ccc& c) { return std::numbers::pi * c.outer.semi_major * c.outer.semi_minor; }

// Owns the scratch for candidate search and refinement; configure once, extract per frame with no
// allocation. Not thread-safe.
class CccExtractor {
public:
    void configure(const CccParams& params, int max_candidates_hint = 0);
    void set_params(const CccParams& params) { params_ = params; }

    // Finds the CCCs among `components` (labelled over `image` cropped at `origin`: component
    // coordinates + origin = `image` coordinates). `image` is the full frame, used for sub-pixel
    // refinement. Returns the CCCs found, largest first; valid until the next extract(). Stops
    // refining once `deadline` has passed (the largest are refined first).
    std::span<const Ccc> extract(ImageView image, const ConnectedComponents& components, Eigen::Vector2i origin,
                                 const CameraModel& camera, const TargetModel& target, const ComponentParams& cparams,
                                 const Deadline& deadline = {});

    // TRACK (paper §4.6): refines the CCC last seen with `previous`, moved by `shift_px` (the
    // predicted image motion, trusted to within `uncertainty_px`), from the grey levels along
    // rays alone: no threshold, no components. It first re-centres on the outer boundary with
    // a few wide rays, then refines as extract() does. False when the boundaries are not where
    // the profile says; the caller then searches a window.
    bool track(ImageView image, const RingProfile& previous, const Eigen::Vector2d& shift_px, double uncertainty_px,
               const CameraModel& camera, const TargetModel& target, Ccc& out);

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
    // The refinement proper, from rays cast at `c0` with the boundaries predicted at distances
    // `inner_pred[k]`, `outer_pred[k]` (≤ 0: no prediction on ray k).
    bool refine_rays(ImageView image, const Eigen::Vector2d& c0, const double* inner_pred, const double* outer_pred,
                     bool has_hole, const CameraModel& camera, const TargetModel& target, Ccc& out,
                     int*& reject_counter);
    // The boundaries' conics from the first n_in / n_out of inner_points_ / outer_points_ (ideal
    // image, about `origin`, divided by `scale`), and the centre: the concentric conics' where the
    // hole is fitted, else the outer ellipse's.
    bool fit_boundaries(int n_in, int n_out, double mean_r_in_px, double scale, int rays, const Eigen::Vector2d& origin,
                        const TargetModel& target, Ccc& out, int*& reject_counter);

    CccParams params_;
    std::vector<Ccc> cccs_;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> candidates_;
    std::vector<Eigen::Vector2d> inner_points_, outer_points_;
    std::vector<float> profile_;
    std::vector<Eigen::Vector2d> directions_;  // unit ray directions
    std::vector<double> inner_pred_, outer_pred_;
    Stats stats_;
};

// Bilinear sample at (u, v) (pixel centres at integers), clamped to the image.
float sample_bilinear(ImageView image, double u, double v);

}  // namespace teleaid
