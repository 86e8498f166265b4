#include "teleaid/goal/goal_store.hpp"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <toml++/toml.h>

#include "teleaid/goal/atomic_file.hpp"

namespace teleaid {
namespace {

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

std::string join_path(const std::string& dir, const std::string& name) {
    return dir.empty() || dir.back() == '/' ? dir + name : dir + "/" + name;
}

}  // namespace

std::string state_to_toml(const OperatorState& s) {
    const auto b = [](bool v) { return v ? "true" : "false"; };
    std::string t;
    t += "# teleaid operator settings, written by the panel (the config's values are the defaults).\n";
    t += "[aid]\n";
    t += std::string("crosshairs = ") + b(s.aid.crosshairs) + "\n";
    t += std::string("wireframe = ") + b(s.aid.wireframe) + "\n";
    t += std::string("orientation_reticle = ") + b(s.aid.orientation_reticle) + "\n";
    t += std::string("orientation_text = ") + b(s.aid.orientation_text) + "\n";
    t += std::string("translation_reticle = ") + b(s.aid.translation_reticle) + "\n";
    t += std::string("translation_text = ") + b(s.aid.translation_text) + "\n";
    t += "\n[threshold]\n";
    t += "threshold_offset = " + std::to_string(s.threshold_offset) + "\n";
    t += "min_contrast = " + std::to_string(s.min_contrast) + "\n";
    t += "\n[tracker]\n";
    t += std::string("tracking = ") + b(s.tracking) + "\n";
    return t;
}

Result<void> parse_state(const std::string& text, const std::string& file, OperatorState& state) {
    toml::table root;
    try {
        root = toml::parse(text, file);
    } catch (const toml::parse_error& e) {
        return make_error(file + ":" + std::to_string(e.source().begin.line) + ": not a valid state file: " +
                          std::string(e.description()));
    }
    OperatorState s = state;
    // Every key the file may hold: section, key, and where it goes (a flag or a bounded integer).
    struct Key {
        const char* section;
        const char* key;
        bool* flag;
        int* integer;
        int lo, hi;
    };
    const Key keys[] = {
        {"aid", "crosshairs", &s.aid.crosshairs, nullptr, 0, 0},
        {"aid", "wireframe", &s.aid.wireframe, nullptr, 0, 0},
        {"aid", "orientation_reticle", &s.aid.orientation_reticle, nullptr, 0, 0},
        {"aid", "orientation_text", &s.aid.orientation_text, nullptr, 0, 0},
        {"aid", "translation_reticle", &s.aid.translation_reticle, nullptr, 0, 0},
        {"aid", "translation_text", &s.aid.translation_text, nullptr, 0, 0},
        {"threshold", "threshold_offset", nullptr, &s.threshold_offset, -128, 127},
        {"threshold", "min_contrast", nullptr, &s.min_contrast, 1, 255},
        {"tracker", "tracking", &s.tracking, nullptr, 0, 0},
    };
    const auto err = [&](const toml::node& n, const std::string& key, const std::string& what) {
        return make_error(file + ":" + std::to_string(line_of(n)) + ": key '" + key + "': " + what);
    };
    for (auto&& [section, node] : root) {
        const std::string name(section.str());
        const toml::table* t = node.as_table();
        if (!t || (name != "aid" && name != "threshold" && name != "tracker"))
            return err(node, name, "unknown section in a state file (known: [aid], [threshold], [tracker])");
        for (auto&& [k, v] : *t) {
            const std::string full = name + "." + std::string(k.str());
            const Key* key = nullptr;
            for (const Key& candidate : keys)
                if (name == candidate.section && k.str() == candidate.key) key = &candidate;
            if (!key) return err(v, full, "unknown key in a state file");
            if (key->flag) {
                const auto* b = v.as_boolean();
                if (!b) return err(v, full, "expected true or false");
                *key->flag = b->get();
            } else {
                const auto* i = v.as_integer();
                if (!i || i->get() < key->lo || i->get() > key->hi)
                    return err(v, full, "expected an integer in " + std::to_string(key->lo) + ".." +
                                            std::to_string(key->hi));
                *key->integer = static_cast<int>(i->get());
            }
        }
    }
    state = s;
    return {};
}

GoalStore::GoalStore(GoalParams params, CameraModel camera, TargetModel target)
    : params_(std::move(params)), camera_(camera), target_(target) {}

Result<void> GoalStore::save_goal(const Goal& goal) const {
    if (params_.file.empty() && params_.directory.empty())
        return make_error("no [goal] file or directory configured: nowhere to save the goal");
    if (!params_.file.empty())
        if (auto r = write_goal_file(params_.file, goal); !r) return r;
    if (!params_.directory.empty()) {
        // The directory of stored goals is made on the first save (its parent must exist).
        if (::mkdir(params_.directory.c_str(), 0750) != 0 && errno != EEXIST)
            return make_error(params_.directory + ": cannot create the goal directory: " + std::strerror(errno));
        if (auto r = write_goal_file(join_path(params_.directory, goal.name + ".toml"), goal); !r) return r;
    }
    return {};
}

Result<Goal> GoalStore::load_goal() const {
    if (params_.file.empty()) return make_error("no [goal] file configured: nothing to load");
    return read_goal_file(params_.file, camera_, target_);
}

Result<std::vector<std::string>> GoalStore::list_goals() const {
    if (params_.directory.empty()) return make_error("no [goal] directory configured: no stored goals");
    DIR* d = ::opendir(params_.directory.c_str());
    if (!d) return make_error(params_.directory + ": cannot open the goal directory: " + std::strerror(errno));
    std::vector<std::string> names;
    while (const dirent* e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n.empty() || n[0] == '.' || n.size() <= 5 || n.compare(n.size() - 5, 5, ".toml") != 0) continue;
        names.push_back(n);
    }
    ::closedir(d);
    std::sort(names.begin(), names.end());
    return names;
}

Result<Goal> GoalStore::next_goal(const std::string& current_name, std::vector<std::string>* skipped) const {
    auto names = list_goals();
    if (!names) return names.error();
    const auto& list = names.value();
    if (list.empty()) return make_error(params_.directory + ": no stored goals (*.toml)");
    // Start after the current goal's file (or at the first name after it, had it gone).
    const std::string current_file = current_name + ".toml";
    std::size_t start = std::upper_bound(list.begin(), list.end(), current_file) - list.begin();
    std::string problems;
    for (std::size_t k = 0; k < list.size(); ++k) {
        const std::string& name = list[(start + k) % list.size()];
        if (name == current_file && list.size() > 1) continue;
        auto g = read_goal_file(join_path(params_.directory, name), camera_, target_);
        if (g) return g;
        if (skipped) skipped->push_back(g.message());
        problems += (problems.empty() ? "" : "; ") + g.message();
    }
    return make_error("no usable stored goal: " + problems);
}

Result<void> GoalStore::save_state(const OperatorState& state) const {
    if (params_.state_file.empty()) return {};
    return write_file_atomically(params_.state_file, state_to_toml(state));
}

Result<void> GoalStore::load_state(OperatorState& state) const {
    if (params_.state_file.empty()) return {};
    if (::access(params_.state_file.c_str(), F_OK) != 0 && errno == ENOENT) return {};
    auto text = read_whole_file(params_.state_file);
    if (!text) return text.error();
    return parse_state(text.value(), params_.state_file, state);
}

OperatorController::OperatorController(const Config& config)
    : handler_(config),
      store_(config.goal, config.camera, config.target),
      state_(OperatorState::from_config(config)) {}

std::vector<std::string> OperatorController::load_at_start() {
    std::vector<std::string> problems;
    if (auto r = store_.load_state(state_); !r) problems.push_back(r.message() + "; using the config's settings");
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
        if (auto r = store_.save_state(state_); !r) o.message += " (settings not saved: " + r.message() + ")";
        o.state_to_save = false;
    }
    return o;
}

}  // namespace teleaid
