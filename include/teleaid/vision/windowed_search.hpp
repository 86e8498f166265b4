// The search of one small window for one CCC (paper §4.6, TRACK: "each of the target features is
// searched in a small area centred at the last known location"). The window gets its own
// threshold — from the grey levels of CCCs already found, or its own Otsu histogram — so a ring
// the whole-image threshold missed (faint, beside a darker panel) is found where it is expected.
// Used by the detector to complete a target seen with four of five CCCs, and by the tracker.
#pragma once

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/ccc.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

// Grey levels to threshold a window with: the middle of dark and bright, with hysteresis.
// dark_level ≥ bright_level means "unknown: use the window's Otsu threshold".
struct WindowLevels {
    double dark_level = 0.0;
    double bright_level = 0.0;
};

// Owns label and CCC scratch for windows up to max_window_px square; search() allocates nothing.
// Not thread-safe.
class WindowedSearch {
public:
    void configure(int max_window_px, const DetectorParams& params);

    // Searches the square window of half-size `radius_px` around `expected_px` (clipped to the
    // image) and returns in `out` the CCC nearest to `expected_px`, if one lies within
    // `radius_px` of it.
    bool search(ImageView image, const Eigen::Vector2d& expected_px, double radius_px, const WindowLevels& levels,
                const CameraModel& camera, const TargetModel& target, Ccc& out);

private:
    DetectorParams params_;
    ConnectedComponents components_;
    CccExtractor extractor_;
    int max_window_px_ = 0;
};

}  // namespace teleaid
