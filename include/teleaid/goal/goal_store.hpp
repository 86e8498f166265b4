// Where goals live on disk ([goal] of the config). The operator's settings (goal.state_file)
// are pipeline/state_file.hpp's; the file work of the panel's commands against both is
// pipeline/housekeeper.hpp's.
//
//   goal.file       the current goal: loaded at start, written by "save goal", read by "load goal"
//   goal.directory  stored goals (*.toml, in file-name order) cycled by "next goal"; "save goal"
//                   also writes a copy there named after the goal
//   goal.state_file the six aid toggles, tracking on/off and the two contrast controls
//
// Every write is atomic (image/atomic_file.hpp). A file that is corrupt, or a goal taken with another
// camera or target, is refused with a message and whatever was in use before stays.
#pragma once

#include <ctime>
#include <optional>
#include <string>
#include <vector>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/goal/goal_file.hpp"
#include "teleaid/goal/goal_params.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

class GoalStore {
public:
    GoalStore(GoalParams params, CameraModel camera, TargetModel target);

    const GoalParams& params() const { return params_; }

    // The goal file, and a copy "<directory>/<name>.toml" when a directory is set.
    Result<void> save_goal(const Goal& goal) const;
    // The goal file, checked against the camera and target.
    Result<Goal> load_goal() const;
    // The first goal after `current_name` in the directory (wrapping round) that loads and
    // matches; files that do not are skipped and named in `skipped` (may be null).
    Result<Goal> next_goal(const std::string& current_name, std::vector<std::string>* skipped = nullptr) const;
    // File names (not paths) of the stored goals, sorted; dot files and temporaries left out.
    Result<std::vector<std::string>> list_goals() const;

private:
    GoalParams params_;
    CameraModel camera_;
    TargetModel target_;
};

}  // namespace teleaid
