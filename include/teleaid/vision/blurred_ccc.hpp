// A CCC measured where the threshold-and-boundary path (ccc.hpp) cannot see it: smeared by
// motion during the exposure or blurred and faint. Straight motion convolves the ring with a
// line segment and defocus with a Gaussian; both keep the image point-symmetric about the
// ring's centre at mid-exposure. So the centre is the point about which the window's grey
// levels are most symmetric: found by Gauss–Newton on I(p) − I(2c − p) over a mask shaped
// like the expected smeared ring (itself point-symmetric about c), with outliers (a card edge
// or clutter smeared into one side) down-weighted. No threshold and no hole component needed.
// The streak (direction, length) follows from the second moments of the window's darkness.
// Checks, each of which a non-CCC fails: the symmetry residual, the darkness of a ring (not a
// dot: across the streak the centre is lighter than the band), and the mass against the ring's.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"

namespace teleaid {

// A straight edge of the card in the image: normal · p = offset_px, the unit normal pointing
// into the card (towards the ring).
struct CardEdge {
    Eigen::Vector2d normal = Eigen::Vector2d::UnitX();
    double offset_px = 0.0;
};

// The card's four edges (target.card_margin_mm beyond the centres) in the image under pose
// T, each as its tangent line where it passes ring i (the lens bends long lines), moved by
// `predicted` − ring i's projection (the card moves with its rings). Returns 4, or 0 when the
// pose does not project.
int card_edges_px(const CameraModel& cam, const TargetModel& target, const Transform& T, int i,
                  const Eigen::Vector2d& predicted, std::array<CardEdge, 4>& edges);

struct BlurredRingGuess {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // distorted image
    // The ring's outer boundary when sharp: x ᵀ outer_form x = 1 about the centre (px⁻²).
    Eigen::Matrix2d outer_form = Eigen::Matrix2d::Identity();
    double inner_over_outer = 0.5;                        // the model's diameter ratio
    Eigen::Vector2d streak_px = Eigen::Vector2d::Zero();  // expected motion over the exposure
    double uncertainty_px = 4.0;                          // of the centre (and the streak's ends)
    // The card's edges where known (TRACK, from the last pose). What lies beyond the card is
    // smeared |streak · normal| / 2 into it, on one side of the ring only, and pulls the
    // symmetry centre off (half a pixel at a 20 px streak past the corner rings' edges; at
    // 25 px the fit fails): pixels that close to an edge are left out, and so are their mirror
    // images about the centre.
    std::array<CardEdge, 4> card_edges{};
    int card_edge_count = 0;
};

struct BlurredRing {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // the symmetry centre (mid-exposure)
    Eigen::Vector2d streak_px = Eigen::Vector2d::Zero();  // from the darkness moments
    double background = 0.0;                              // grey level around the ring
    double darkness = 0.0;          // ring's darkest mean depth below the background (grey levels)
    double asymmetry = 0.0;         // RMS of I(p) − I(2c − p) over the inlier pairs / the ring's depth
    double outlier_fraction = 0.0;  // pairs given no weight (something smeared into one side)
    double hole_ratio = 0.0;        // darkness at the centre / at ±(R+r)/2 across the streak
    double mass_ratio = 0.0;        // darkness mass / (depth × ring area)
    // Outer radius from the darkness moments across the streak (defocus makes it larger).
    double radius_px = 0.0;
    int iterations = 0;
    int pixels = 0;           // in the mask
    int pixels_left_out = 0;  // of the footprint, near a card edge or mirroring one (card_edges)
};

// Limits of the checks.
struct BlurredRingLimits {
    double max_asymmetry = 0.22;
    double max_outlier_fraction = 0.35;
    double max_hole_ratio = 0.92;
    double min_mass_ratio = 0.45, max_mass_ratio = 1.8;
    double min_darkness = 6.0;  // grey levels
    // Of the footprint's pixels, at least this fraction clear of the card's edges: a thin
    // slab left between them leaves the centre along the streak to a few pairs.
    double min_kept_fraction = 0.15;
};

// Owns scratch for windows up to max_pixels; measure() allocates nothing. Not thread-safe.
class BlurredRingMeter {
public:
    explicit BlurredRingMeter(int max_pixels = 160 * 160);
    bool measure(ImageView image, const BlurredRingGuess& guess, const BlurredRingLimits& limits, BlurredRing& out);
    // Why the last measure() failed (a static string; "" on success).
    const char* reason() const { return reason_; }

private:
    std::vector<int> mask_x_, mask_y_;
    std::vector<float> values_;
    std::vector<std::uint32_t> integral_;  // the matched filter's window
    const char* reason_ = "";
};

}  // namespace teleaid
