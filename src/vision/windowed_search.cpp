#include "teleaid/vision/windowed_search.hpp"

#include <algorithm>
#include <cmath>

#include "teleaid/vision/threshold.hpp"

namespace teleaid {

void WindowedSearch::configure(int max_window_px, const DetectorParams& params) {
    params_ = params;
    max_window_px_ = max_window_px;
    components_.configure(max_window_px, max_window_px);
    extractor_.configure(params.ccc);
}

bool WindowedSearch::search(ImageView image, const Eigen::Vector2d& expected_px, double radius_px,
                            const WindowLevels& levels, const CameraModel& camera, const TargetModel& target,
                            Ccc& out) {
    const int half = static_cast<int>(std::ceil(std::min(radius_px, 0.5 * max_window_px_ - 1.0)));
    const int x0 = std::max(0, static_cast<int>(std::floor(expected_px.x())) - half);
    const int y0 = std::max(0, static_cast<int>(std::floor(expected_px.y())) - half);
    const int x1 = std::min(image.width, static_cast<int>(std::floor(expected_px.x())) + half + 2);
    const int y1 = std::min(image.height, static_cast<int>(std::floor(expected_px.y())) + half + 2);
    if (x1 - x0 < 8 || y1 - y0 < 8) return false;
    const ImageView window = image.crop(x0, y0, x1 - x0, y1 - y0);

    UniformThreshold threshold;
    if (levels.dark_level < levels.bright_level) {
        const double mid = 0.5 * (levels.dark_level + levels.bright_level) + params_.threshold.threshold_offset;
        const double delta =
            params_.threshold.hysteresis_max_fraction * 0.5 * (levels.bright_level - levels.dark_level);
        threshold.low = static_cast<std::uint8_t>(std::clamp(std::lround(mid - delta), 1L, 255L));
        threshold.high = static_cast<std::uint8_t>(std::clamp(std::lround(mid + delta), 1L, 255L));
    } else {
        Histogram h;
        compute_histogram(window, h);
        const int t = otsu_threshold(h);
        threshold.low = threshold.high =
            static_cast<std::uint8_t>(std::clamp(t + params_.threshold.threshold_offset, 1, 255));
    }
    components_.label(window, threshold.tiles());
    const auto cccs =
        extractor_.extract(image, components_, Eigen::Vector2i(x0, y0), camera, target, params_.components);
    double best = radius_px;
    bool found = false;
    for (const Ccc& c : cccs) {
        const double d = (c.centre_px - expected_px).norm();
        if (d <= best) {
            best = d;
            out = c;
            found = true;
        }
    }
    return found;
}

}  // namespace teleaid
