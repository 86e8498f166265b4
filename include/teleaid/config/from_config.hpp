// Each component's parameters out of a Config: components take their own parameters, never
// the whole configuration (docs/DESIGN.md "Layering"); the assembling is config's job.
#pragma once

#include "teleaid/config/config.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/pipeline/operator_state.hpp"
#include "teleaid/pipeline/vision_stage.hpp"

namespace teleaid {

VisionStageParams vision_stage_params(const Config& config);
// [aid] and [threshold]'s contrast controls, no goal.
OperatorState initial_operator_state(const Config& config);
// The camera, the target and [buttons]' contrast steps.
CommandHandler command_handler(const Config& config);
// [goal], checked against [camera] and [target].
GoalStore goal_store(const Config& config);

}  // namespace teleaid
