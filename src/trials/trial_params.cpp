#include "teleaid/trials/trial_params.hpp"

#include <filesystem>

namespace teleaid {

std::string trial_results_path(const TrialParams& params, const std::string& state_file) {
    if (!params.results.empty()) return params.results;
    if (state_file.empty()) return {};
    return (std::filesystem::path(state_file).parent_path() / "trials.csv").string();
}

}  // namespace teleaid
