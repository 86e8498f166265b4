// The whole calibration from images: detect and number the grid in every view, calibrate, then
// measure the centres again through the estimated lens (each ring boundary undistorted before
// its conic fit, so the centre is exact under the real lens too) and calibrate once more from
// there. Views where the grid is not found are reported with the reason and skipped.
#pragma once

#include <string>
#include <vector>

#include "teleaid/calib/calibration.hpp"
#include "teleaid/calib/grid_detector.hpp"
#include "teleaid/calib/grid_target.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

struct ViewImage {
    std::string name;
    Image image;
};

struct ViewReport {
    std::string name;
    bool found = false;
    std::string reason;   // why not, when not found
    int points = 0;       // numbered circles
    int points_used = 0;  // of them, with a two-boundary centre (the ones calibrated on)
    int cccs = 0;         // CCCs seen
};

struct ImageCalibration {
    CalibrationResult result;
    std::vector<ViewReport> reports;     // one per image, in input order
    std::vector<CalibrationView> views;  // the points of the final round
    int rounds = 0;
};

// Numbered circle centres of one view, as calibration input (two-boundary centres only).
CalibrationView calibration_view(const std::string& name, const GridDetection& detection);

// All images must have one size. `rounds` ≥ 1 (2: re-measure through the first estimate).
Result<ImageCalibration> calibrate_images(const std::vector<ViewImage>& images, const GridTarget& target,
                                          const CalibrationOptions& options, const GridDetectorParams& params = {},
                                          int rounds = 2);

}  // namespace teleaid
