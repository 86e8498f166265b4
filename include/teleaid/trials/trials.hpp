// Trial mode's statistics (paper §6.3–6.5): a randomised balanced schedule of trials, the CSV of
// trial results the service appends to, and the per-subject summary with the paper's 99%
// two-tail ranges x̄ ± c, c = t₀.₉₉₅(n−1)·s/√n, plus Welch's t-test.
//
// Pure functions over plain structs; no files are opened here (the caller reads and writes).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "teleaid/result.hpp"

namespace teleaid {

// ---- the schedule (Table 6.3-1)

struct ScheduledTrial {
    int subject = 0;         // 1-based
    int trial = 0;           // 1-based, in the order they are run
    int start_location = 0;  // 1-based
    bool aid = false;        // the aid shown on this trial
};

// Every subject runs each of `locations` start locations twice, once with the aid and once
// without, in an order shuffled per subject (the paper's 16 trials of 8 locations). The same
// seed gives the same schedule.
std::vector<ScheduledTrial> make_trial_schedule(int subjects, int locations, std::uint64_t seed);

// TOML: `[[trial]]` tables with subject, trial, start_location, aid; a comment header with the
// seed. `read` names the file (`source_name`) and the line of a bad entry.
std::string trial_schedule_toml(const std::vector<ScheduledTrial>& schedule, std::uint64_t seed);
Result<std::vector<ScheduledTrial>> read_trial_schedule(std::string_view toml_text, const std::string& source_name);

// ---- the results (one CSV line per trial)

struct TrialResult {
    int subject = 0;
    int trial = 0;
    int start_location = 0;
    bool aid = false;
    double time_s = 0.0;
    double position_error_cm = 0.0;
    double orientation_error_deg = 0.0;
};

// The CSV header the service writes; further columns may follow these seven.
inline constexpr std::string_view kTrialCsvHeader =
    "subject,trial,start_location,aid,time_s,position_error_cm,orientation_error_deg";

std::string trial_csv_line(const TrialResult& r);  // without the newline
// Parses the whole file: the header must name the seven columns (in any order; more may
// follow); every error names `source_name`, the line and the column.
Result<std::vector<TrialResult>> parse_trial_csv(std::string_view text, const std::string& source_name);

// ---- the summary (Table 6.5-1, Figures 6.5-1…6)

enum class TrialMeasure { kTimeS, kPositionErrorCm, kOrientationErrorDeg };
inline constexpr TrialMeasure kTrialMeasures[] = {TrialMeasure::kTimeS, TrialMeasure::kPositionErrorCm,
                                                  TrialMeasure::kOrientationErrorDeg};
const char* measure_name(TrialMeasure m);  // "time_s", "position_error_cm", "orientation_error_deg"

struct TrialSummary {
    int subject = 0;
    bool aid = false;
    TrialMeasure measure = TrialMeasure::kTimeS;
    int n = 0;
    double mean = 0.0;
    double s = 0.0;     // sample deviation (n − 1)
    double t = 0.0;     // t₀.₉₉₅ with n − 1 degrees of freedom
    double c = 0.0;     // t·s/√n
    double low = 0.0;   // mean − c
    double high = 0.0;  // mean + c
    // Per subject and measure (the same in both rows): the two 99% ranges do not overlap
    // (the paper's rule), and Welch's two-sided p-value of the difference of the means.
    bool significant = false;
    double welch_p = 1.0;
};

// The upper `p` quantile of Student's t with `dof` degrees of freedom (Boost.Math).
double student_t_quantile(double p, double dof);
// Welch's unequal-variance t-test: two-sided p-value.
double welch_p_value(double mean_a, double s_a, int n_a, double mean_b, double s_b, int n_b);

// One row per subject × aid condition × measure, ordered by subject, measure, aid (yes first).
// An error when a subject has fewer than two trials in a condition (no deviation, no range).
Result<std::vector<TrialSummary>> summarise_trials(const std::vector<TrialResult>& results);

}  // namespace teleaid
