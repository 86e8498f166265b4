// Where goals and the operator's settings live on disk ([goal] of the config), and the
// controller that runs panel commands against them.
//
//   goal.file       the current goal: loaded at start, written by "save goal", read by "load goal"
//   goal.directory  stored goals (*.toml, in file-name order) cycled by "next goal"; "save goal"
//                   also writes a copy there named after the goal
//   goal.state_file the six aid toggles, tracking on/off and the two contrast controls
//
// Every write is atomic (atomic_file.hpp). A file that is corrupt, or a goal taken with another
// camera or target, is refused with a message and whatever was in use before stays.
#pragma once

#include <ctime>
#include <optional>
#include <string>
#include <vector>

#include "teleaid/config/config.hpp"
#include "teleaid/goal/goal_file.hpp"
#include "teleaid/goal/goal_params.hpp"
#include "teleaid/goal/operator_state.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// The state file: [aid] the six toggles, [threshold] threshold_offset and min_contrast,
// [tracker] tracking. Unknown keys and out-of-range values are refused ("FILE:LINE: ...").
std::string state_to_toml(const OperatorState& state);
// Fills only what the text names into `state`; on error `state` is untouched.
Result<void> parse_state(const std::string& text, const std::string& file, OperatorState& state);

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

    Result<void> save_state(const OperatorState& state) const;
    // Missing file: ok, nothing changes (first start). Corrupt: an error, `state` untouched.
    Result<void> load_state(OperatorState& state) const;

private:
    GoalParams params_;
    CameraModel camera_;
    TargetModel target_;
};

// Runs panel commands: CommandHandler for the state, GoalStore for the files. One thread owns
// it (the input thread is the natural one: saves fsync, which may take tens of ms on an SD
// card, and must not stall a frame); it needs the newest pose, and its state() goes to the
// vision and display stages after every command whose outcome has `changed` bits.
class OperatorController {
public:
    explicit OperatorController(const Config& config);

    // Loads the state file, then the goal file. Returns the problems (to log as warnings); the
    // config's settings and no goal stay wherever a file is missing or refused.
    std::vector<std::string> load_at_start();

    // Applies the command and does its file work (save, load, next goal; writes the state file
    // when the settings changed). A failed file operation gives refused = true and the error
    // in `message`, the previous goal staying. kSnapshot is returned with io = kSnapshot.
    CommandOutcome handle(Command command, const std::optional<Transform>& T_camera_target_now, std::time_t wall_time);

    const OperatorState& state() const { return state_; }
    OperatorState& state() { return state_; }
    const GoalStore& store() const { return store_; }

private:
    CommandHandler handler_;
    GoalStore store_;
    OperatorState state_;
};

}  // namespace teleaid
