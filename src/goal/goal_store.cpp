#include "teleaid/goal/goal_store.hpp"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid {
namespace {

std::string join_path(const std::string& dir, const std::string& name) {
    return dir.empty() || dir.back() == '/' ? dir + name : dir + "/" + name;
}

}  // namespace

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

}  // namespace teleaid
