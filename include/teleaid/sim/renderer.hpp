// The synthetic camera: renders the five-CCC target physically — supersampled pixel area,
// perspective, plumb_bob distortion, defocus blur, gain/offset, shading, sensor noise, clutter
// and decoy rings — and returns the exact ground truth. A test instrument and the demo source.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/sim/render_kernel.hpp"

namespace teleaid {

// Something between the camera and the target (a gripper finger, a cable): a rotated rectangle
// in the image, drawn over the scene before the blur, with anti-aliased edges. Nothing is drawn
// while either half size is 0. A ring it touches is not `visible` in the truth.
struct ImageOccluder {
    double u_px = 0.0, v_px = 0.0;  // centre
    double half_length_px = 0.0;    // along `angle`
    double half_width_px = 0.0;     // across it
    double angle = 0.0;             // radians, from the image's u axis towards v
    double reflectance = 0.12;      // under the scene's white/black levels, no shading
    bool active() const { return half_length_px > 0.0 && half_width_px > 0.0; }
    // Signed distance of an image point from the rectangle's edge in px (negative inside).
    double signed_distance_px(double u, double v) const;
};

struct SceneParams {
    Transform T_camera_target = Transform::Identity();
    // Grey level of the white card under full light, and the black level the sensor adds.
    double white_level = 210.0;
    double black_level = 12.0;
    // Ring darkness: ring reflectance = 1 − contrast (1 = black ink, 0.4 = faint grey).
    double contrast = 0.92;
    // Uneven light: reflectance is multiplied by 1 + shading · (a linear ramp from −1 to 1 across
    // the image along shading_dir (radians)).
    double shading = 0.0;
    double shading_dir = 0.0;
    // With shading_half_extent_px > 0 the ramp is local instead: −1..1 over ± that many px about
    // shading_centre_px along shading_dir, clamped beyond (light falling off across the card).
    double shading_centre_px[2] = {0.0, 0.0};
    double shading_half_extent_px = 0.0;
    // Lens vignetting: light × (1 − vignetting · r² / r_corner²), r from the image centre.
    double vignetting = 0.0;
    double noise_sigma = 0.0;               // grey levels, Gaussian, added after blur
    double blur_sigma_px = 0.0;             // defocus, Gaussian σ in pixels
    double motion_blur_px[2] = {0.0, 0.0};  // linear motion blur over the exposure (du, dv px)
    int clutter = 0;                        // random shapes (rectangles, dots, bars) on the panel around the card
    int decoys = 0;                         // non-concentric rings and rings of the wrong ratio on the panel
    int extra_cccs = 0;                     // genuine CCCs of the model's size on the panel, off the target's pattern
    std::array<bool, kTargetPoints> ring_present{true, true, true, true, true};  // false: covered
    ImageOccluder occluder;                                                      // none by default
    double card_margin_mm = 18.0;  // white card beyond the CCC centres' rectangle
    double panel_level = 0.55;     // panel reflectance around the card
    std::uint64_t seed = 1;
    int supersample = 8;           // N×N samples per pixel near edges
    bool supersample_all = false;  // testing: supersample every pixel, not only those near edges
};

struct RenderTruth {
    Transform T_camera_target = Transform::Identity();
    std::array<Eigen::Vector2d, kTargetPoints> points_px{};  // distort(project(P_i))
    // Ring fully inside the image and in front of the camera (and present, and not touched by
    // the occluder).
    std::array<bool, kTargetPoints> visible{};
    std::array<double, kTargetPoints> ring_minor_px{};  // apparent minor axis of the outer edge
    bool target_present = true;                         // all five rings present and visible
};

// Owns the lookup tables (per-pixel rays) and scratch buffers for one camera; configure once,
// render many frames without allocating. Not thread-safe: one renderer per thread.
class SyntheticRenderer {
public:
    SyntheticRenderer(const CameraModel& camera, const TargetModel& target);
    // Renders into `out` (camera.width × camera.height).
    RenderTruth render(const SceneParams& scene, MutableImageView out);
    // One exposure made of parts (sub-intervals, each with its own pose and linear motion blur):
    // the pixels are the mean of the parts' light, the noise and the truth are `mid`'s (the
    // scene at mid-exposure). Motion that is not a uniform image shift (rotation, approach,
    // acceleration) is rendered as it happens this way.
    RenderTruth render_exposure(const SceneParams& mid, std::span<const SceneParams> parts, MutableImageView out);
    // Truth only (no pixels).
    RenderTruth truth(const SceneParams& scene) const;
    const CameraModel& camera() const { return camera_; }
    const TargetModel& target() const { return target_; }

private:
    CameraModel camera_;
    TargetModel target_;
    PixelRays rays_;
    std::vector<float> radiance_;  // scratch, width × height
    std::vector<float> scratch_;
    std::vector<float> exposure_;  // render_exposure's sum of parts

    void render_radiance(const SceneParams& scene);  // into radiance_, noise-free
};

// Random scenes across an envelope, for accuracy evaluation and tests.
struct SceneEnvelope {
    double depth_min_mm = 150.0, depth_max_mm = 1500.0;
    // Pitch and yaw ranges (degrees, R = Rz(roll) Ry(yaw) Rx(pitch)); roll is any.
    double pitch_min_deg = -70.0, pitch_max_deg = 70.0;
    double yaw_min_deg = -70.0, yaw_max_deg = 70.0;
    double noise_max = 4.0;
    double blur_max_px = 1.2;
    double contrast_min = 0.4;
    double min_ring_minor_px = 6.0;
    int clutter_max = 12;
    int decoys_max = 4;
    // The harsher envelopes' extras (the defaults leave the scenes above unchanged).
    double noise_min = 0.0, blur_min_px = 0.0, contrast_max = 1.0;
    int clutter_min = 0, decoys_min = 0;
    // > 0: the depth range instead follows from the rings' outer diameter in px (on axis).
    double ring_outer_px_min = 0.0, ring_outer_px_max = 0.0;
    // > 1: a light ramp of this ratio (brightest / darkest, drawn between min and max) across
    // the card instead of across the image.
    double card_light_ratio_min = 0.0, card_light_ratio_max = 0.0;
    double vignetting_max = 0.0;
    double white_min = 120.0, white_max = 240.0;
};

// The named envelopes of `teleaid evaluate`: "full", "paper", "small" (6–12 px rings, defocus
// σ 1.2–2 px, contrast 0.25–0.45, noise σ 3–6, a 2–3× light ramp across the card, vignetting,
// heavy clutter and decoys). False for an unknown name.
bool envelope_from_name(std::string_view name, const CameraModel& camera, SceneEnvelope& out);

// Draws a scene in which all five rings are fully visible with minor axis ≥ min_ring_minor_px
// (retrying internally), deterministic for a given seed.
SceneParams sample_scene(const SyntheticRenderer& renderer, const SceneEnvelope& envelope, std::uint64_t seed);

}  // namespace teleaid
