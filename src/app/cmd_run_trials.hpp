// Trial mode's file side for `run` and `replay` (paper §6.3): the [trials] schedule read for one
// subject, resumed after the last trial already in the results, and each recorded trial appended
// atomically to the results CSV that `teleaid trials report` reads.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "teleaid/config/config.hpp"
#include "teleaid/pipeline/trial_recorder.hpp"
#include "teleaid/result.hpp"

namespace teleaid::app {

// The whole header line the service writes: the report's seven columns, then the components.
std::string trial_results_header();

// Appends one line to the results CSV (a new file gets the header first) by writing the whole
// file again atomically (image/atomic_file.hpp): after a crash the file holds every earlier line
// and this one or not, never half a line. A file with another header is refused.
Result<void> append_trial_line(const std::string& path, const std::string& line);

class TrialSession {
public:
    // Null (not an error) when [trials] has no schedule. Errors: the schedule or the results
    // file cannot be read, or has no trial for the subject.
    static Result<std::unique_ptr<TrialSession>> create(const Config& config, TrialRecorderParams::Clock clock,
                                                        std::int64_t frame_period_ns = 0);

    TrialRecorder& recorder() { return *recorder_; }
    const std::string& results_path() const { return results_path_; }
    int recorded() const { return recorded_; }
    // "subject 1, 3 of 16 trials of S.toml recorded in R.csv", for the log.
    const std::string& describe() const { return description_; }

    // Logs what the recorder did and appends each recorded trial. False when a line could not
    // be written (it is in the log, whole).
    bool drain();

private:
    TrialSession() = default;
    std::unique_ptr<TrialRecorder> recorder_;
    std::string results_path_;
    std::string description_;
    int recorded_ = 0;
};

}  // namespace teleaid::app
