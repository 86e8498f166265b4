// [goal]: where goals and the operator's settings are kept.
#pragma once

#include <string>

namespace teleaid {

struct GoalParams {
    std::string file;        // goal loaded at start and written by "save goal" ("" for none)
    std::string directory;   // stored goals cycled through by the panel ("" for none)
    std::string state_file;  // display toggles and contrast settings ("" for none)
};

}  // namespace teleaid
