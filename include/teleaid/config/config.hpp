// teleaid's configuration, read from TOML (firmware-config/teleaid.toml documents every key).
// Errors name the file, the line and the key.
#pragma once

#include <string>
#include <vector>

#include "teleaid/capture/source_params.hpp"
#include "teleaid/display/display_params.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/pose_error.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/goal/goal_params.hpp"
#include "teleaid/input/input_params.hpp"
#include "teleaid/pipeline/pipeline_params.hpp"
#include "teleaid/result.hpp"
#include "teleaid/service/service_params.hpp"
#include "teleaid/telemetry/telemetry_params.hpp"
#include "teleaid/track/tracker_params.hpp"
#include "teleaid/trials/trial_params.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

struct Config {
    std::string source_path;            // the file it was read from ("<embedded>" for the default)
    std::vector<std::string> warnings;  // "FILE:LINE: key 'a.b': ..." for deprecated keys, to log
    CameraModel camera;
    TargetModel target;
    DetectorParams detector;
    Transform T_tool_camera = Transform::Identity();
    PoseErrorMode pose_error_mode = PoseErrorMode::exact;
    SourceParams source;
    SceneSourceParams scene_source;  // [scene_source]; enabled only where the section is present
    PipelineParams pipeline;
    TrackerParams tracker;
    DisplayParams display;
    AidParams aid;
    InputParams input;
    GoalParams goal;
    ServiceParams service;
    TelemetryParams telemetry;
    TrialParams trials;
};

// Reads and validates a config file. Unknown sections or keys, wrong types and out-of-range
// values are errors "FILE:LINE: key 'section.key': what is wrong".
Result<Config> load_config(const std::string& path);
// Same, from text already in memory; `name` stands for the file in messages.
Result<Config> parse_config(const std::string& toml_text, const std::string& name);
// The embedded default (the paper's target, a 640×480 camera): the same text as
// firmware-config/teleaid.toml, compiled in.
Config default_config();
const char* default_config_text();

}  // namespace teleaid
