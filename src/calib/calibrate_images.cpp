#include "teleaid/calib/calibrate_images.hpp"

namespace teleaid {

CalibrationView calibration_view(const std::string& name, const GridDetection& detection) {
    CalibrationView v;
    v.name = name;
    for (const GridPoint& p : detection.points) {
        if (!p.concentric) continue;
        v.ids.push_back(p.id);
        v.points_px.push_back(p.centre_px);
    }
    return v;
}

Result<ImageCalibration> calibrate_images(const std::vector<ViewImage>& images, const GridTarget& target,
                                          const CalibrationOptions& options, const GridDetectorParams& params,
                                          int rounds) {
    if (images.empty()) return make_error("no images");
    const int width = images.front().image.width(), height = images.front().image.height();
    for (const ViewImage& v : images)
        if (v.image.width() != width || v.image.height() != height)
            return make_error(v.name + ": " + std::to_string(v.image.width()) + "x" + std::to_string(v.image.height()) +
                              " differs from the first image's " + std::to_string(width) + "x" +
                              std::to_string(height));
    GridDetector detector(target, width, height, params);
    CameraModel camera;  // first round: no lens model, the centres of the distorted image's conics
    camera.width = width;
    camera.height = height;
    camera.cx = 0.5 * (width - 1);
    camera.cy = 0.5 * (height - 1);
    camera.distortion = {};
    ImageCalibration out;
    for (int round = 0; round < std::max(1, rounds); ++round) {
        out.reports.clear();
        out.views.clear();
        for (const ViewImage& v : images) {
            const GridDetection d = detector.detect(v.image.view(), camera);
            ViewReport r;
            r.name = v.name;
            r.found = d.found;
            r.reason = d.reason;
            r.cccs = d.cccs_seen;
            r.points = static_cast<int>(d.points.size());
            if (d.found) {
                out.views.push_back(calibration_view(v.name, d));
                r.points_used = static_cast<int>(out.views.back().ids.size());
            }
            out.reports.push_back(r);
        }
        auto result = calibrate_camera(out.views, target, width, height, options, round > 0 ? &camera : nullptr);
        if (!result) return result.error();
        const std::string first = out.result.initialisation;
        out.result = std::move(*result);
        if (round > 0) out.result.initialisation = first + ", then centres re-measured through it";
        camera = out.result.camera;
        out.rounds = round + 1;
    }
    return out;
}

}  // namespace teleaid
