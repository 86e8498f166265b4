// [trials]: trial mode (paper §6.3), the schedule the service runs and where the results go.
#pragma once

#include <string>

namespace teleaid {

struct TrialParams {
    std::string schedule;    // `teleaid trials schedule`'s TOML ("" : trial mode off)
    int subject = 1;         // whose trials in the schedule are run
    std::string results;     // the CSV appended to; "" : trials.csv beside [goal] state_file
    double average_s = 0.5;  // the final error is the mean pose error over this long before "done"
};

// Where the results go: `results`, or trials.csv in the directory of `state_file` ("" when
// neither says).
std::string trial_results_path(const TrialParams& params, const std::string& state_file);

}  // namespace teleaid
