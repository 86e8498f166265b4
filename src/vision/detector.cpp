#include "teleaid/vision/detector.hpp"

#include <chrono>

namespace teleaid {

namespace {

using Clock = std::chrono::steady_clock;

double us_since(Clock::time_point t0, Clock::time_point t1) {
    return std::chrono::duration<double, std::micro>(t1 - t0).count();
}

}  // namespace

Detector::Detector(const CameraModel& camera, const TargetModel& target, const DetectorParams& params)
    : camera_(camera), target_(target), params_(params) {
    threshold_.configure(camera.width, camera.height, params.threshold);
    components_.configure(camera.width, camera.height);
    cccs_.configure(params.ccc);
}

const Detection& Detector::detect(ImageView image) {
    Detection& out = result_;
    out.found = false;
    out.reason = "";
    out.ccc_count = 0;
    out.times = StageTimes{};
    last_cccs_ = {};
    if (image.width != camera_.width || image.height != camera_.height) {
        out.reason = "image size differs from the camera's in the config";
        return out;
    }
    const auto t0 = Clock::now();
    const TileThresholds thresholds = threshold_.compute(image);
    const auto t1 = Clock::now();
    components_.label(image, thresholds);
    const auto t2 = Clock::now();
    last_cccs_ = cccs_.extract(image, components_, Eigen::Vector2i::Zero(), camera_, target_, params_.components);
    const auto t3 = Clock::now();
    out.ccc_count = static_cast<int>(last_cccs_.size());
    out.times.threshold_us = us_since(t0, t1);
    out.times.components_us = us_since(t1, t2);
    out.times.ccc_us = us_since(t2, t3);
    solve(last_cccs_, out);
    out.times.total_us = us_since(t0, Clock::now());
    return out;
}

bool Detector::solve(std::span<const Ccc> cccs, Detection& out) {
    const auto t0 = Clock::now();
    out.found = false;
    if (static_cast<int>(cccs.size()) < kTargetPoints) {
        out.reason = cccs.empty() ? "no CCC in view" : "fewer than five CCCs in view";
        out.times.target_us = us_since(t0, Clock::now());
        return false;
    }
    const int matches = find_target_matches(cccs, target_, params_.target, matches_);
    const auto t1 = Clock::now();
    out.times.target_us = us_since(t0, t1);
    if (matches == 0) {
        out.reason = "no five CCCs form the target";
        out.times.pose_us = 0.0;
        return false;
    }
    out.reason = "the target's pose does not fit its points";
    for (int k = 0; k < matches; ++k) {
        std::array<Eigen::Vector2d, kTargetPoints> pts;
        for (int i = 0; i < kTargetPoints; ++i) pts[i] = cccs[matches_[k].ccc[i]].centre_px;
        PlanarPose pose;
        if (!estimate_planar_pose(camera_, target_.points_mm, pts, params_.pose, pose)) continue;
        // A good correspondence fits to a small fraction of a pixel; allow more for large
        // (blurred, near) rings whose centres are harder.
        double mean_radius = 0.0;
        for (int i = 0; i < kTargetPoints; ++i) {
            const Ccc& c = cccs[matches_[k].ccc[i]];
            mean_radius += std::sqrt(c.outer.semi_major * c.outer.semi_minor) / kTargetPoints;
        }
        if (pose.rms_px > params_.target.max_reprojection_rms_px + 0.02 * mean_radius) continue;
        // The target's printed face must look at the camera: its z axis points away.
        if (pose.T_camera_target.linear()(2, 2) <= 0.0) continue;
        out.found = true;
        out.reason = "";
        out.points_px = pts;
        for (int i = 0; i < kTargetPoints; ++i) out.cccs[i] = cccs[matches_[k].ccc[i]];
        out.pose = pose;
        break;
    }
    out.times.pose_us = us_since(t1, Clock::now());
    return out.found;
}

}  // namespace teleaid
