// Where a calibration goes: the [camera] section of teleaid's config (docs/DESIGN.md "Configuration"), written
// atomically, and the OpenCV / ROS camera-info YAML (camera_matrix, distortion_coefficients,
// plumb_bob) in both directions, so that calibrations made elsewhere carry over. The YAML is
// read and written by hand for this fixed format: no YAML library.
#pragma once

#include <string>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// The shortest text that reads back as the same double, written as a TOML float ("580.0").
std::string toml_number(double v);

// The [camera] table, preceded by `comment` (each line prefixed with "# "). teleaid's config
// reader accepts the text as a whole config.
std::string camera_toml(const CameraModel& camera, const std::string& comment = "");

// A ROS camera_info YAML (what camera_calibration_parsers writes; OpenCV reads the same keys).
std::string camera_yaml(const CameraModel& camera, const std::string& camera_name = "teleaid");
// Reads either form: the ROS one (image_width, image_height, camera_matrix: {rows, cols, data},
// distortion_model, distortion_coefficients) and OpenCV FileStorage's (%YAML:1.0, !!opencv-matrix
// with rows, cols, dt, data; image_width/image_height optional there, then `fallback_width` ×
// `fallback_height`). Distortion must be plumb_bob: 4 or 5 coefficients (more only if zero).
// Errors name FILE:LINE.
Result<CameraModel> parse_camera_yaml(const std::string& text, const std::string& name, int fallback_width = 0,
                                      int fallback_height = 0);
Result<CameraModel> load_camera_yaml(const std::string& path, int fallback_width = 0, int fallback_height = 0);

}  // namespace teleaid
