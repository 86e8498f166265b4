#include "teleaid/pipeline/operator_controller.hpp"

#include <unistd.h>

#include <cerrno>

#include "teleaid/pipeline/state_file.hpp"

namespace teleaid {

OperatorController::OperatorController(const CommandHandler& handler, const GoalStore& store,
                                       const OperatorState& initial)
    : handler_(handler), store_(store), state_(initial) {}

std::vector<std::string> OperatorController::load_at_start() {
    std::vector<std::string> problems;
    if (auto r = load_state_file(store_.params().state_file, state_); !r)
        problems.push_back(r.message() + "; using the config's settings");
    if (!store_.params().file.empty()) {
        if (::access(store_.params().file.c_str(), F_OK) != 0 && errno == ENOENT) return problems;  // no goal yet
        if (auto g = store_.load_goal())
            state_.goal = std::move(g).value();
        else
            problems.push_back(g.message() + "; starting without a goal");
    }
    return problems;
}

CommandOutcome OperatorController::handle(Command command, const std::optional<Transform>& pose, std::time_t wall_time) {
    CommandOutcome o = handler_.apply(state_, command, pose, wall_time);
    switch (o.io) {
        case CommandOutcome::Io::kSaveGoal:
            o.io = CommandOutcome::Io::kNone;
            if (auto r = store_.save_goal(*state_.goal); !r) {
                o.refused = true;
                o.message = "goal not saved: " + r.message();
            } else {
                o.message = "goal " + state_.goal->name + " saved";
            }
            break;
        case CommandOutcome::Io::kLoadGoal:
        case CommandOutcome::Io::kNextGoal: {
            const bool next = o.io == CommandOutcome::Io::kNextGoal;
            o.io = CommandOutcome::Io::kNone;
            auto g = next ? store_.next_goal(state_.goal ? state_.goal->name : std::string()) : store_.load_goal();
            if (!g) {
                o.refused = true;
                o.message = std::string(next ? "next goal" : "goal") + " not loaded: " + g.message() +
                            (state_.goal ? "; keeping " + state_.goal->name : std::string());
            } else {
                state_.goal = std::move(g).value();
                o.changed |= kChangedGoal;
                o.message = "goal " + state_.goal->name + " loaded";
            }
            break;
        }
        case CommandOutcome::Io::kNone:
        case CommandOutcome::Io::kSnapshot:
            break;
    }
    if (o.state_to_save) {
        if (auto r = save_state_file(store_.params().state_file, state_); !r)
            o.message += " (settings not saved: " + r.message() + ")";
        o.state_to_save = false;
    }
    return o;
}

}  // namespace teleaid
