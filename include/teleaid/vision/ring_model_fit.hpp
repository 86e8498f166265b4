// A small, faint CCC measured by fitting a model of its image to the pixels (issue 11): where
// the ring is 6–12 px across, defocused by 1–2 px and barely darker than its card, no threshold
// separates the hole and point symmetry alone is at the mercy of the noise. The model is the
// sharp ring (an ellipse and its concentric copy scaled by k), blurred by a Gaussian of σ px,
// over a background that may slope across the window:
//
//   I(p) = B + g·(p − c) − D·(Φ(d_outer(p)/σ) − Φ(d_inner(p)/σ))
//
// with d the signed distance (px, positive inside) to each boundary. Levenberg–Marquardt over
// (c, the ellipse, σ, B, D, g) with k the model's, Huber-weighted against clutter at the
// window's edge. Fitted centres are a few hundredths of a pixel from the truth where
// thresholded ones are tenths. The checks a non-CCC fails: the hole (a dark disk fitted to the
// same pixels must explain them worse by several σ), the darkness and residual against the
// noise, the centre's uncertainty.
#pragma once

#include <vector>

#include <Eigen/Core>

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
    EllipseParams outer;                                   // sharp outer boundary (distorted image)
    double blur_sigma_px = 0.0;                            // defocus and pixel together
    double background = 0.0, darkness = 0.0;               // grey levels
    double rms_residual = 0.0;                             // grey levels, inliers
    double darkness_snr = 0.0;                             // the ring's template energy over the noise
    double centre_sigma_px = 0.0;                          // from the fit's covariance, larger axis
    double hole_snr = 0.0;  // √(SSE of a dark disk − SSE of the ring) / noise: the hole's evidence
    int iterations = 0;
    int pixels = 0;
};

struct RingModelLimits {
    double min_hole_snr = 2.5;
    double min_darkness = 6.0;          // grey levels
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
