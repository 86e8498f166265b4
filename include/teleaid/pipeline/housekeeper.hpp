// The file side of the operator's commands (docs/DESIGN.md "Threads"): the goal and state files
// read at start, the HousekeepingRequests the vision stage hands over (save goal, load goal, next
// goal, the state file, snapshots) and the state written at the end. The vision thread applies
// each command itself (VisionStage::apply, CommandHandler) so that it acts on the next frame;
// everything that touches a file is done here, on the housekeeping thread, so that an fsync on an
// SD card never stalls a frame. `teleaid run` and `teleaid replay --panel` both use it.
//
// Every outcome is logged (spdlog), with the messages the service has always written: the
// journal is where an admin reads what the panel did.
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "teleaid/goal/goal_file.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/pipeline/operator_state.hpp"
#include "teleaid/pipeline/vision_stage.hpp"

namespace teleaid {

class Pipeline;

// What one request came to.
struct HousekeepingDone {
    bool saved = true;           // false: a save was asked for and failed (logged as an error)
    std::optional<Goal> loaded;  // a goal read for kLoadGoal / kNextGoal, for the vision stage
    bool snapshot = false;       // the display is to write a snapshot
};

class Housekeeper {
public:
    explicit Housekeeper(GoalStore store);

    // `initial` (the config's settings, no goal) with the state file's settings and the goal
    // file's goal applied. A missing file is a first start; a refused one is a warning, and the
    // config's settings or no goal stay. Call before the vision thread starts.
    OperatorState load_at_start(OperatorState initial) const;

    // One request. `write`: false when a later request of the same batch makes this one's file
    // write needless (superseded()). `running`: false once the pipeline has stopped; saves are
    // still done then, loads and snapshots (which need the pipeline) are not.
    HousekeepingDone handle(const HousekeepingRequest& request, bool write, bool running) const;

    // Takes every request waiting in the pipeline's ring and does them in order, writing each file
    // once per batch: a loaded goal goes to the vision thread (Pipeline::post_goal), a snapshot to
    // the callback given to on_snapshot(). Returns false when a save failed. From one thread only.
    bool drain(Pipeline& pipeline, bool running);

    // Where a snapshot request goes (the display sink's request_snapshot); none: only logged.
    void on_snapshot(std::function<void()> request_snapshot) { snapshot_ = std::move(request_snapshot); }

    // The operator's state at the end (the vision stage's, its thread joined) into the state file.
    // False (logged) when it could not be written; nothing to do without a state file.
    bool save_final(const OperatorState& state) const;

    const GoalStore& store() const { return store_; }

private:
    GoalStore store_;
    std::function<void()> snapshot_;
    std::vector<HousekeepingRequest> batch_;
};

// Whether a later request in `batch` makes request `i`'s file write needless: the state file holds
// only the newest state, and a goal saved again under the same name only the newest pose.
bool superseded(const std::vector<HousekeepingRequest>& batch, std::size_t i);

}  // namespace teleaid
