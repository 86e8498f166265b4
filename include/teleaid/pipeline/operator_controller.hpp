// Runs panel commands against the goal and state files in one thread (docs/DESIGN.md
// "Layering": it joins input's commands, display's toggles and goal's files, so it sits in
// pipeline).
#pragma once

#include <ctime>
#include <optional>
#include <string>
#include <vector>

#include "teleaid/goal/goal_store.hpp"
#include "teleaid/pipeline/operator_state.hpp"

namespace teleaid {

// Runs panel commands: CommandHandler for the state, GoalStore for the files. One thread owns
// it (the input thread is the natural one: saves fsync, which may take tens of ms on an SD
// card, and must not stall a frame); it needs the newest pose, and its state() goes to the
// vision and display stages after every command whose outcome has `changed` bits.
class OperatorController {
public:
    // `initial`: the config's settings and no goal (OperatorState::initial).
    OperatorController(const CommandHandler& handler, const GoalStore& store, const OperatorState& initial);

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
