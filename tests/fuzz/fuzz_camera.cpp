// Camera calibration files (calib/camera_file.hpp): ROS/OpenCV YAML on any text gives a camera
// with positive focal lengths or an error naming the file; the TOML form is the config's
// [camera] section (fuzz_config).
#include <cmath>
#include <cstdint>

#include "fuzz_support.hpp"
#include "teleaid/calib/camera_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto camera = teleaid::parse_camera_yaml(teleaid::fuzz::text_of(data, size), "camera.yaml", 640, 480);
    if (camera.ok() && !(camera->fx > 0.0 && camera->fy > 0.0)) __builtin_trap();
    return 0;
}
