// A small, faint CCC measured by fitting a model of its image to the pixels (issue 11): where
// the ring is 6–12 px across, defocused by 1–2 px and barely darker than its card, no threshold
// separates the hole and point symmetry alone is at the mercy of the noise. The model is the
// sharp ring (an ellipse and its concentric copy scaled by k), blurred by a Gaussian of σ px,
// over a background that may slope across the window:
//
//   I(p) = B + g·(p − c) − D·(G_σ ∗ 1_outer − G_σ ∗ 1_inner)(p)
//
// with 1 the disk inside each boundary and G_σ ∗ its blurred image (tabulated: the edge
// function Φ of the distance is wrong for holes this small). Levenberg–Marquardt over
// (c, the ellipse, σ, B, D, g) with k the model's, Huber-weighted against clutter at the
// window's edge. Fitted centres are a few hundredths of a pixel from the truth where
// thresholded ones are tenths. The checks a non-CCC fails: the hole (a dark disk fitted to the
// same pixels must explain them worse by several σ), the darkness and residual against the
// noise, the centre's uncertainty.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/ellipse_fit.hpp"

namespace teleaid {

struct RingModelGuess {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // distorted image
    double radius_px = 4.0;                               // outer radius, roughly
    double inner_over_outer = 0.5;                        // the model's diameter ratio
    double uncertainty_px = 2.0;                          // of the centre
    double noise_sigma = 2.0;                             // the image's, grey levels
};

struct RingModel {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // the ellipses' common centre, distorted image
    EllipseParams outer;                                  // sharp outer boundary (distorted image)
    double blur_sigma_px = 0.0;                           // defocus and pixel together
    double background = 0.0, darkness = 0.0;              // grey levels
    double rms_residual = 0.0;                            // grey levels, inliers
    double darkness_snr = 0.0;                            // the ring's template energy over the noise
    double centre_sigma_px = 0.0;                         // from the fit's covariance, larger axis
    double hole_snr = 0.0;  // √(SSE of a dark disk − SSE of the ring) / noise: the hole's evidence
    int iterations = 0;
    int pixels = 0;
};

struct RingModelLimits {
    double min_hole_snr = 2.5;
    double min_darkness = 6.0;  // grey levels
    double min_darkness_snr = 12.0;
    double max_residual_over_noise = 1.6;
    double max_centre_sigma_px = 0.35;
    double min_axis_ratio = 0.25;       // minor/major: pitch to ≈ 75°
    double max_blur_over_radius = 0.9;  // σ against the outer radius: past it the hole is gone
};

// The model's ring coverage P (0..1, 1 = fully dark band) on a (2·half + 1)² grid centred on the
// ring: a circular ring of outer radius `radius_px`, hole ratio k, blurred by `blur_px`. For
// matched filtering where the fit would be too costly.
void ring_template(double radius_px, double k, double blur_px, int half, std::vector<float>& out);

// Owns scratch for windows up to max_pixels; fit() allocates nothing. Not thread-safe.
class RingModelFitter {
public:
    explicit RingModelFitter(int max_pixels = 48 * 48);
    bool fit(ImageView image, const RingModelGuess& guess, const RingModelLimits& limits, RingModel& out);
    // Why the last fit() failed (a static string; "" on success).
    const char* reason() const { return reason_; }

private:
    std::vector<float> x_, y_, value_;  // window pixels relative to the guess
    const char* reason_ = "";
};

}  // namespace teleaid

namespace teleaid {

// The five rings of one target fitted together (issue 11): where each ring alone is too small
// for its hole to be told from a dark dot (6–8 px across under 1.5–2 px of blur), the five
// share one pose and one blur, so their holes are weighed together. The model is the one
// above for each ring, its centre and ellipse given by the pose through the camera, with its
// own background, slope and darkness. Levenberg–Marquardt over (pose, σ, and per ring B, D, g):
// the light first at the guess's pose, then all. Accepted where every ring is dark enough and
// the five contrasts D/B agree (one print under one light), the model fits to the noise, the
// five holes together are seen (the same fit with dark disks is worse by min_hole_snr_total σ)
// and each ring shows some, and each ring's own centre, let go of the pose, stays where the
// pose puts it (a stray ring beside an incomplete target does not). The caller tells the
// layout's two planar poses apart (cost, rotation_sigma_deg).
struct TargetRingsFit {
    Transform T_camera_target = Transform::Identity();
    std::array<Eigen::Vector2d, kTargetPoints> centre_px{};  // distorted image
    std::array<EllipseParams, kTargetPoints> outer{};        // distorted image, local affine
    std::array<double, kTargetPoints> darkness{}, background{};
    std::array<double, kTargetPoints> hole_snr{};  // each ring's share of the hole evidence
    double hole_snr_total = 0.0;                   // √(Σ ΔSSE) / noise over the five
    double blur_sigma_px = 0.0;
    double rms_residual = 0.0;        // grey levels, inliers
    double cost = 0.0;                // the fit's Huber cost (grey levels²), set once the pose is fitted
    double rotation_sigma_deg = 0.0;  // the pose's orientation uncertainty (largest axis, 1σ)
    double centre_shift_px = 0.0;     // largest move of a centre from the guess pose's
    // Each ring's own centre (let go of the pose) from the pose's: px, and χ² (2 dof) against
    // its uncertainty.
    std::array<double, kTargetPoints> ring_offset_px{}, ring_offset_chi2{};
    int iterations = 0;
};

struct TargetRingsLimits {
    double min_hole_snr_total = 6.0;  // the five holes together
    double min_ring_hole_snr = 0.0;   // and each one shows some: a dark dot among four rings fails here
    double min_darkness = 6.0;        // grey levels, each ring
    double max_contrast_ratio = 2.0;  // the most against the least D/B of the five
    double max_residual_over_noise = 1.5;
    double max_centre_shift_px = 2.5;
    double max_blur_px = 3.0;
    double max_ring_offset_px = 0.8;     // a ring's own centre from the pose's
    double max_ring_offset_chi2 = 13.8;  // χ²(2) at 0.1 %
};

// The pixels of the five rings' windows, each relative to its ring's window centre.
struct RingWindowPixels {
    std::vector<float> x, y, value;
    std::vector<std::uint8_t> ring;  // which ring a pixel belongs to
    // Each ring's share of its window's pixels at the sensor's top level (a light ramp clips one
    // end of the card): its background is then only a lower bound.
    std::array<double, kTargetPoints> clipped{};
};

// Owns scratch for the five windows; fit() allocates nothing. Not thread-safe.
class TargetRingsFitter {
public:
    TargetRingsFitter(const CameraModel& camera, const TargetModel& target);
    bool fit(ImageView image, const Transform& T_camera_target_guess, double noise_sigma,
             const TargetRingsLimits& limits, TargetRingsFit& out);
    const char* reason() const { return reason_; }

private:
    CameraModel camera_;
    TargetModel target_;
    RingWindowPixels pixels_;
    const char* reason_ = "";
};

}  // namespace teleaid
