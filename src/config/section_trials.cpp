#include "sections.hpp"

namespace teleaid::config_detail {

void read_trials_section(Reader& r, const Section& s, Config& cfg) {
    TrialParams& p = cfg.trials;
    r.only_keys(s, {"schedule", "subject", "results", "average_s"});
    r.string(s, "schedule", p.schedule);
    r.integer(s, "subject", p.subject, 1, 1'000'000);
    r.string(s, "results", p.results);
    r.number(s, "average_s", p.average_s, Range{0.0, 60.0, true});
    if (!r.failed() && !p.schedule.empty() && trial_results_path(p, cfg.goal.state_file).empty())
        r.fail_key(r.line_of(s, "schedule"), s, "results",
                   "a schedule needs somewhere for the results: set results, or [goal] state_file (then "
                   "trials.csv beside it)");
}

}  // namespace teleaid::config_detail
