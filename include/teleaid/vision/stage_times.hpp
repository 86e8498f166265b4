// How long each stage of the detection took on one frame, µs. Plain data: the detector and the
// tracker fill it, the pipeline, the display and the logs read it (docs/DESIGN.md "Layering").
#pragma once

namespace teleaid {

struct StageTimes {
    double threshold_us = 0.0;
    double components_us = 0.0;
    double ccc_us = 0.0;
    double target_us = 0.0;
    double pose_us = 0.0;
    double total_us = 0.0;
};

}  // namespace teleaid
