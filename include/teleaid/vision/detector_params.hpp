// Every tunable of the detector, one struct per stage; units in names where not mm/radians.
// Plain data so that the config layer can fill it without depending on the vision code.
#pragma once

namespace teleaid {

struct ThresholdParams {
    // Edge of a threshold tile (px). The local window is 3×3 tiles; where it lacks contrast the
    // threshold comes from coarser tiles (2×, 4×, … the size), so large uniform areas (the
    // inside of a near ring) still get a threshold from their surroundings.
    int tile_px = 8;
    // Operator contrast control 1 (paper §4.6): minimum local contrast (max − min, grey levels)
    // for a window to set a threshold. Lower finds fainter targets, higher ignores texture.
    int min_contrast = 24;
    // The minimum contrast is also at least this many times the image's noise σ (estimated
    // per frame), so sensor noise on flat areas never becomes components.
    double noise_factor = 7.0;
    // Operator contrast control 2 (paper §4.6): shifts the threshold from the middle of the
    // local range, in grey levels; positive makes more pixels dark (thicker rings).
    int threshold_offset = 0;
    // Hysteresis along each row (a Schmitt trigger): a run switches to dark only below the
    // threshold minus δ and back to bright only above it plus δ, δ = min(hysteresis_sigmas × noise
    // σ, hysteresis_max_fraction × local contrast). Noise on flat areas near the threshold then
    // cannot chop rows into thousands of runs.
    double hysteresis_sigmas = 3.0;
    double hysteresis_max_fraction = 0.2;
};

struct ComponentParams {
    // Dark components smaller than this (px) are not considered as rings.
    int min_ring_area_px = 14;
};

struct CccParams {
    int min_hole_area_px = 3;
    // Small rings whose hole blur has closed in the binary image (no hole component) are still
    // candidates up to this ring area (px), if the grey level at their centre rises by at least
    // min_blob_bump of the ring's contrast.
    int max_blob_area_px = 400;
    double min_blob_bump = 0.25;
    // The paper's rule: ring and hole centroids coincide, within
    // centroid_tolerance_px + centroid_tolerance_rel × sqrt(ring area).
    double centroid_tolerance_px = 1.0;
    double centroid_tolerance_rel = 0.08;
    // Accepted ring-area / hole-area (the model's (D² − d²) / d² = 3 for 20/10 mm), wide for
    // blur and threshold shifts.
    double min_area_ratio = 1.0;
    double max_area_ratio = 9.0;
    // A filled ellipse has area 4π·sqrt(det Σ); allowed relative deviation (shape check).
    double ellipse_fill_tolerance = 0.2;
    // Rays cast for the sub-pixel boundaries of each CCC, at most: a ring gets about one per
    // pixel of its outer perimeter (a power of two, kMinRays..kMaxRays). More find centres with
    // less noise on large rings, at some cost per ring. Above kMaxProfileRays a CCC keeps no ray
    // profile, so the first TRACK frame after ACQUIRE searches windows instead of refining from it.
    static constexpr int kMinRays = 16, kMaxRays = 256, kMaxProfileRays = 64;
    int rays = 64;
    // Sampling step along each ray (px, 0.1..1). The mid-level crossing sits at the edge's
    // inflection, where linear interpolation between samples is exact to third order, so TRACK
    // samples twice as coarsely as ACQUIRE.
    double ray_step_px = 0.25;
    // Generalised eigenvalue check that the two fitted conics are images of concentric circles
    // with the model's diameter ratio: allowed relative deviation of the measured ratio².
    double max_ratio_deviation = 0.45;
    double max_degeneracy = 0.25;
    // Holes narrower than this (semi-minor axis, px) are too blurred for that check to mean
    // anything: they fail it softly and the centre comes from the outer boundary alone.
    double min_inner_fit_px = 3.0;
    // CCCs considered per frame at most (the rest are dropped, largest first kept).
    int max_candidates = 48;
    // When no target forms from the CCCs above (motion-smeared or blurred rings), this many
    // dark components at most are measured by point symmetry (blurred_ccc.hpp) instead; 0: off.
    int symmetry_candidates = 24;
    // The whole detection's time budget per frame, ms: once spent, the search stops (largest
    // candidates first) and the frame is reported as not found. Under two fifths of a 30 fps
    // frame interval; 0: none (offline tools only).
    double time_budget_ms = 12.0;
};

// The rays a CCC refinement casts: [ccc] rays within the accepted range.
inline int ccc_ray_count(const CccParams& p) {
    return p.rays < CccParams::kMinRays   ? CccParams::kMinRays
           : p.rays > CccParams::kMaxRays ? CccParams::kMaxRays
                                          : p.rays;
}

struct TargetParams {
    // The fifth point predicted by the corners' homography must lie within this fraction of
    // the ring's apparent outer radius.
    double p5_tolerance_rel = 0.35;
    // Accepted reprojection RMS after the pose fit (px), plus a part of the ring radius.
    double max_reprojection_rms_px = 0.8;
    // The ring sizes measured and predicted from the pose must agree to this fraction.
    double max_size_mismatch = 0.25;
};

struct PoseParams {
    int max_iterations = 30;
};

struct DetectorParams {
    ThresholdParams threshold;
    ComponentParams components;
    CccParams ccc;
    TargetParams target;
    PoseParams pose;
};

}  // namespace teleaid
