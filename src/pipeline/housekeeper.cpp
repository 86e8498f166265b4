#include "teleaid/pipeline/housekeeper.hpp"

#include <unistd.h>

#include <cerrno>
#include <string>

#include <spdlog/spdlog.h>

#include "teleaid/pipeline/pipeline.hpp"
#include "teleaid/pipeline/state_file.hpp"

namespace teleaid {

Housekeeper::Housekeeper(GoalStore store) : store_(std::move(store)) { batch_.reserve(64); }

OperatorState Housekeeper::load_at_start(OperatorState initial) const {
    OperatorState state = std::move(initial);
    const GoalParams& p = store_.params();
    if (Result<void> r = load_state_file(p.state_file, state); !r.ok())
        spdlog::warn("state: {} (the config's settings are used)", r.message());
    if (p.file.empty()) return state;
    if (::access(p.file.c_str(), F_OK) != 0 && errno == ENOENT) {
        spdlog::info("goal: none saved yet ({} does not exist)", p.file);
        return state;
    }
    if (auto g = store_.load_goal(); g.ok()) {
        spdlog::info("goal: '{}' loaded from {}", g->name, p.file);
        state.goal = std::move(g).value();
    } else {
        spdlog::warn("goal: {}", g.message());
    }
    return state;
}

HousekeepingDone Housekeeper::handle(const HousekeepingRequest& r, bool write, bool running) const {
    using K = HousekeepingRequest::Kind;
    HousekeepingDone done;
    const GoalParams& p = store_.params();
    if (r.kind == K::kLog) {
        if (!r.message.empty()) spdlog::info("panel: {}", r.message);
        return done;
    }
    spdlog::info("panel: {}", r.message);
    switch (r.kind) {
        case K::kLog: break;
        case K::kSaveState:
            if (write && !p.state_file.empty())
                if (Result<void> w = save_state_file(p.state_file, r.state); !w.ok()) {
                    spdlog::error("state: {}", w.message());
                    done.saved = false;
                }
            break;
        case K::kSaveGoal:
            if (!r.state.goal || !write) break;
            if (p.file.empty() && p.directory.empty()) {
                spdlog::warn("goal: no [goal] file or directory configured: '{}' not saved", r.state.goal->name);
                break;
            }
            if (Result<void> w = store_.save_goal(*r.state.goal); !w.ok()) {
                spdlog::error("goal: {}", w.message());
                done.saved = false;
                break;
            }
            spdlog::info("goal: '{}' saved to {}", r.state.goal->name, p.file.empty() ? p.directory : p.file);
            break;
        case K::kLoadGoal:
        case K::kNextGoal: {
            if (!running) {
                spdlog::info("goal: stopping, not loaded");
                break;
            }
            std::vector<std::string> skipped;
            auto g = r.kind == K::kLoadGoal ? store_.load_goal()
                                            : store_.next_goal(r.state.goal ? r.state.goal->name : "", &skipped);
            for (const auto& s : skipped) spdlog::warn("goal: skipped {}", s);
            if (!g.ok()) {
                spdlog::error("goal: {} (the previous goal stays)", g.message());
                break;
            }
            spdlog::info("goal: '{}' loaded", g->name);
            done.loaded = std::move(g).value();
            break;
        }
        case K::kSnapshot: done.snapshot = running; break;
    }
    return done;
}

bool Housekeeper::drain(Pipeline& pipeline, bool running) {
    batch_.clear();
    HousekeepingRequest request;
    while (pipeline.poll_housekeeping(request)) batch_.push_back(std::move(request));
    bool ok = true;
    for (std::size_t i = 0; i < batch_.size(); ++i) {
        HousekeepingDone done = handle(batch_[i], !superseded(batch_, i), running);
        ok = done.saved && ok;
        if (done.loaded && !pipeline.post_goal(std::optional<Goal>(std::move(done.loaded))))
            spdlog::warn("goal: vision queue full, try again");
        if (done.snapshot && snapshot_) snapshot_();
    }
    return ok;
}

bool Housekeeper::save_final(const OperatorState& state) const {
    if (store_.params().state_file.empty()) return true;
    if (Result<void> w = save_state_file(store_.params().state_file, state); !w.ok()) {
        spdlog::error("state: {}", w.message());
        return false;
    }
    return true;
}

bool superseded(const std::vector<HousekeepingRequest>& batch, std::size_t i) {
    using K = HousekeepingRequest::Kind;
    const HousekeepingRequest& r = batch[i];
    for (std::size_t j = i + 1; j < batch.size(); ++j) {
        if (r.kind == K::kSaveState && batch[j].kind == K::kSaveState) return true;
        if (r.kind == K::kSaveGoal && batch[j].kind == K::kSaveGoal && r.state.goal && batch[j].state.goal &&
            r.state.goal->name == batch[j].state.goal->name)
            return true;
    }
    return false;
}

}  // namespace teleaid
