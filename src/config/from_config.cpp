#include "teleaid/config/from_config.hpp"

namespace teleaid {

VisionStageParams vision_stage_params(const Config& config) {
    VisionStageParams p;
    p.camera = config.camera;
    p.target = config.target;
    p.detector = config.detector;
    p.tracker = config.tracker;
    p.T_tool_camera = config.T_tool_camera;
    p.pose_error_mode = config.pose_error_mode;
    p.aid = config.aid;
    p.threshold_offset_step = config.input.threshold_offset_step;
    p.min_contrast_step = config.input.min_contrast_step;
    return p;
}

OperatorState initial_operator_state(const Config& config) {
    return OperatorState::initial(config.aid, config.detector.threshold);
}

CommandHandler command_handler(const Config& config) {
    return CommandHandler(config.camera, config.target, config.input.threshold_offset_step,
                          config.input.min_contrast_step);
}

GoalStore goal_store(const Config& config) { return GoalStore(config.goal, config.camera, config.target); }

}  // namespace teleaid
