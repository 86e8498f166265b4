// Random scenes across an envelope (renderer.hpp): a pose with all five rings fully in view and
// large enough, and random appearance. Deterministic per seed.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "teleaid/sim/renderer.hpp"
#include "teleaid/sim/rng.hpp"

namespace teleaid {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool acceptable(const RenderTruth& t, double min_minor) {
    if (!t.target_present) return false;
    for (double m : t.ring_minor_px)
        if (!(m >= min_minor)) return false;
    return true;
}

// Pixel offsets of the rings' outer edges relative to the target centre's projection, for the
// target at depth `depth` on the optical axis (pinhole, an estimate used to place the centre).
void extent_estimate(const CameraModel& cam, const TargetModel& target, const Eigen::Matrix3d& R, double depth,
                     double& left, double& right, double& top, double& bottom, bool& ok) {
    const double ro = target.ring_outer_radius_mm();
    left = top = 0.0;
    right = bottom = 0.0;
    ok = true;
    const Eigen::Vector3d t(0.0, 0.0, depth);
    for (const auto& P : target.points_mm)
        for (int k = 0; k < 16; ++k) {
            const double a = 2.0 * kPi * k / 16.0;
            const Eigen::Vector3d Q = R * (P + Eigen::Vector3d(ro * std::cos(a), ro * std::sin(a), 0.0)) + t;
            if (!(Q.z() > 1e-6)) {
                ok = false;
                return;
            }
            const double du = cam.fx * Q.x() / Q.z(), dv = cam.fy * Q.y() / Q.z();
            left = std::min(left, du);
            right = std::max(right, du);
            top = std::min(top, dv);
            bottom = std::max(bottom, dv);
        }
}

// The scene's appearance, drawn first so that it does not depend on how many poses were tried.
void draw_appearance(Rng& rng, const SceneEnvelope& envelope, SceneParams& scene) {
    scene.noise_sigma = rng.uniform(0.0, std::max(0.0, envelope.noise_max));
    scene.blur_sigma_px = rng.uniform(0.0, std::max(0.0, envelope.blur_max_px));
    scene.contrast = rng.uniform(std::clamp(envelope.contrast_min, 0.0, 1.0), 1.0);
    scene.white_level = rng.uniform(120.0, 240.0);
    scene.black_level = rng.uniform(0.0, 30.0);
    scene.shading = rng.uniform(0.0, 0.3);
    scene.shading_dir = rng.uniform(-kPi, kPi);
    scene.panel_level = rng.uniform(0.3, 0.75);
    scene.clutter = rng.integer(0, std::max(0, envelope.clutter_max));
    scene.decoys = rng.integer(0, std::max(0, envelope.decoys_max));
    scene.seed = rng.next();
}

// The harsher envelopes' extras, from a stream of their own so the plain envelopes' scenes stay
// as they were. True when the light ramp runs across the card (set_card_ramp, once posed).
bool draw_envelope_extras(std::uint64_t seed, const SceneEnvelope& envelope, SceneParams& scene) {
    std::uint64_t z2 = seed ^ 0x5EC0DD5A3B1E55EDull;
    Rng extra(splitmix64(z2));
    if (envelope.noise_min > 0.0)
        scene.noise_sigma = extra.uniform(envelope.noise_min, std::max(envelope.noise_min, envelope.noise_max));
    if (envelope.blur_min_px > 0.0)
        scene.blur_sigma_px = extra.uniform(envelope.blur_min_px, std::max(envelope.blur_min_px, envelope.blur_max_px));
    if (envelope.contrast_max < 1.0)
        scene.contrast = extra.uniform(envelope.contrast_min, std::max(envelope.contrast_min, envelope.contrast_max));
    if (envelope.clutter_min > 0)
        scene.clutter = extra.integer(envelope.clutter_min, std::max(envelope.clutter_min, envelope.clutter_max));
    if (envelope.decoys_min > 0)
        scene.decoys = extra.integer(envelope.decoys_min, std::max(envelope.decoys_min, envelope.decoys_max));
    if (envelope.white_min != 120.0 || envelope.white_max != 240.0)
        scene.white_level = extra.uniform(envelope.white_min, envelope.white_max);
    if (envelope.vignetting_max > 0.0) scene.vignetting = extra.uniform(0.0, envelope.vignetting_max);
    const bool card_ramp = envelope.card_light_ratio_max > 1.0;
    if (card_ramp) {
        // ratio = (1 + s) / (1 − s)
        const double ratio = extra.uniform(std::max(1.0, envelope.card_light_ratio_min), envelope.card_light_ratio_max);
        scene.shading = (ratio - 1.0) / (ratio + 1.0);
    }
    return card_ramp;
}

// The envelope's depth range (mm), or the one its ring sizes in px give on axis.
void depth_range_mm(const SceneEnvelope& envelope, const CameraModel& cam, const TargetModel& target, double& dmin,
                    double& dmax) {
    dmin = std::max(1.0, std::min(envelope.depth_min_mm, envelope.depth_max_mm));
    dmax = std::max(dmin, std::max(envelope.depth_min_mm, envelope.depth_max_mm));
    if (envelope.ring_outer_px_min > 0.0 && envelope.ring_outer_px_max >= envelope.ring_outer_px_min) {
        const double f = 0.5 * (cam.fx + cam.fy);
        dmin = f * target.ring_outer_diameter_mm / envelope.ring_outer_px_max;
        dmax = f * target.ring_outer_diameter_mm / envelope.ring_outer_px_min;
    }
}

// The light ramp across the card: from the target's centre over its longest image extent.
void set_card_ramp(const RenderTruth& t, SceneParams& scene) {
    Eigen::Vector2d lo = t.points_px[0], hi = t.points_px[0];
    for (const auto& p : t.points_px) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    scene.shading_centre_px[0] = 0.5 * (lo.x() + hi.x());
    scene.shading_centre_px[1] = 0.5 * (lo.y() + hi.y());
    scene.shading_half_extent_px = std::max(4.0, 0.5 * (hi - lo).norm());
}

// Giving up on the envelope: as near head-on as the envelope allows, centred, shrinking the
// depth from the far end until the rings are large enough and the target still fits.
void pose_head_on(const SyntheticRenderer& renderer, const SceneEnvelope& envelope, double dmin, double dmax,
                  SceneParams& scene) {
    constexpr double kDeg = kPi / 180.0;
    const CameraModel& cam = renderer.camera();
    PitchYawRoll flat;
    flat.pitch = std::clamp(0.0, std::min(envelope.pitch_min_deg, envelope.pitch_max_deg),
                            std::max(envelope.pitch_min_deg, envelope.pitch_max_deg)) *
                 kDeg;
    flat.yaw = std::clamp(0.0, std::min(envelope.yaw_min_deg, envelope.yaw_max_deg),
                          std::max(envelope.yaw_min_deg, envelope.yaw_max_deg)) *
               kDeg;
    const Eigen::Matrix3d R_flat = rotation_from_pitch_yaw_roll(flat);
    Eigen::Vector2d xy(0.0, 0.0);
    cam.normalized_from_pixel(Eigen::Vector2d(0.5 * (cam.width - 1), 0.5 * (cam.height - 1)), xy);
    for (double depth = dmax; depth >= 0.1 * dmin; depth *= 0.97) {
        scene.T_camera_target = make_transform(R_flat, depth * Eigen::Vector3d(xy.x(), xy.y(), 1.0));
        if (acceptable(renderer.truth(scene), envelope.min_ring_minor_px)) return;
    }
    scene.T_camera_target = make_transform(R_flat, dmin * Eigen::Vector3d(xy.x(), xy.y(), 1.0));
}

}  // namespace

SceneParams sample_scene(const SyntheticRenderer& renderer, const SceneEnvelope& envelope, std::uint64_t seed) {
    std::uint64_t z = seed ^ 0x7E1EA1D5CE9E5EEDull;
    Rng rng(splitmix64(z));
    const CameraModel& cam = renderer.camera();
    const TargetModel& target = renderer.target();

    SceneParams scene;
    draw_appearance(rng, envelope, scene);
    const bool card_ramp = draw_envelope_extras(seed, envelope, scene);
    double dmin, dmax;
    depth_range_mm(envelope, cam, target, dmin, dmax);
    constexpr double kDeg = kPi / 180.0;
    const double margin = 2.0;

    for (int attempt = 0; attempt < 2000; ++attempt) {
        // Depth log-uniform: as many near scenes (large, strongly perspective) as far ones.
        const double depth = dmin * std::exp(rng.uniform() * std::log(dmax / dmin));
        PitchYawRoll pyr;
        pyr.pitch = rng.uniform(envelope.pitch_min_deg, envelope.pitch_max_deg) * kDeg;
        pyr.yaw = rng.uniform(envelope.yaw_min_deg, envelope.yaw_max_deg) * kDeg;
        pyr.roll = rng.uniform(-kPi, kPi);
        const Eigen::Matrix3d R = rotation_from_pitch_yaw_roll(pyr);
        double left, right, top, bottom;
        bool ok;
        extent_estimate(cam, target, R, depth, left, right, top, bottom, ok);
        if (!ok) continue;
        const double u_lo = margin - left, u_hi = cam.width - 1 - margin - right;
        const double v_lo = margin - top, v_hi = cam.height - 1 - margin - bottom;
        if (u_lo > u_hi || v_lo > v_hi) continue;
        const Eigen::Vector2d uv(rng.uniform(u_lo, u_hi), rng.uniform(v_lo, v_hi));
        Eigen::Vector2d xy;
        if (!cam.normalized_from_pixel(uv, xy)) continue;
        scene.T_camera_target = make_transform(R, depth * Eigen::Vector3d(xy.x(), xy.y(), 1.0));
        const RenderTruth t = renderer.truth(scene);
        if (acceptable(t, envelope.min_ring_minor_px)) {
            if (card_ramp) set_card_ramp(t, scene);
            return scene;
        }
    }
    pose_head_on(renderer, envelope, dmin, dmax, scene);
    return scene;
}

}  // namespace teleaid

namespace teleaid {

bool envelope_from_name(std::string_view name, const CameraModel& camera, SceneEnvelope& out) {
    (void)camera;
    SceneEnvelope e;
    if (name == "full") {
    } else if (name == "paper") {
        e.depth_min_mm = 180.0;
        e.depth_max_mm = 720.0;
        e.pitch_min_deg = -32.0;
        e.pitch_max_deg = 77.0;
        e.yaw_min_deg = -25.0;
        e.yaw_max_deg = 40.0;
    } else if (name == "small") {
        e.ring_outer_px_min = 6.0;
        e.ring_outer_px_max = 12.0;
        e.pitch_min_deg = e.yaw_min_deg = -35.0;
        e.pitch_max_deg = e.yaw_max_deg = 35.0;
        e.min_ring_minor_px = 5.0;
        e.blur_min_px = 1.2;
        e.blur_max_px = 2.0;
        e.contrast_min = 0.25;
        e.contrast_max = 0.45;
        e.noise_min = 3.0;
        e.noise_max = 6.0;
        e.card_light_ratio_min = 2.0;
        e.card_light_ratio_max = 3.0;
        e.vignetting_max = 0.4;
        e.clutter_min = 12;
        e.clutter_max = 24;
        e.decoys_min = 4;
        e.decoys_max = 8;
    } else {
        return false;
    }
    out = e;
    return true;
}

}  // namespace teleaid
