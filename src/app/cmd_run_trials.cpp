#include "cmd_run_trials.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid::app {

std::string trial_results_header() { return std::string(kTrialCsvHeader) + "," + std::string(kTrialCsvExtraHeader); }

Result<void> append_trial_line(const std::string& path, const std::string& line) {
    std::string text;
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
        auto old = read_whole_file(path);
        if (!old) return old.error();
        text = std::move(old).value();
    } else if (errno != ENOENT) {
        return make_error(path + ": cannot read: " + std::strerror(errno));
    }
    const std::string header = trial_results_header();
    if (text.empty()) {
        text = header + "\n";
    } else {
        const std::string_view first = std::string_view(text).substr(0, text.find('\n'));
        if (first != header)
            return make_error(path + ":1: not teleaid's trial results header (" + header + "); not appended to");
        if (text.back() != '\n') text += '\n';
    }
    text += line;
    text += '\n';
    return write_file_atomically(path, text);
}

Result<std::unique_ptr<TrialSession>> TrialSession::create(const Config& config, TrialRecorderParams::Clock clock,
                                                           std::int64_t frame_period_ns) {
    const TrialParams& p = config.trials;
    if (p.schedule.empty()) return std::unique_ptr<TrialSession>();
    auto text = read_whole_file(p.schedule);
    if (!text) return make_error("[trials] schedule: " + text.message());
    auto all = read_trial_schedule(*text, p.schedule);
    if (!all) return all.error();
    TrialRecorderParams rp;
    for (const ScheduledTrial& t : *all)
        if (t.subject == p.subject) rp.schedule.push_back(t);
    if (rp.schedule.empty())
        return make_error(p.schedule + ": no trial for subject " + std::to_string(p.subject) + " ([trials] subject)");
    std::stable_sort(rp.schedule.begin(), rp.schedule.end(),
                     [](const ScheduledTrial& a, const ScheduledTrial& b) { return a.trial < b.trial; });

    std::unique_ptr<TrialSession> s(new TrialSession());
    s->results_path_ = trial_results_path(p, config.goal.state_file);
    // Resuming: after the last of this subject's trials already in the results.
    struct stat st {};
    if (::stat(s->results_path_.c_str(), &st) == 0) {
        auto csv = read_whole_file(s->results_path_);
        if (!csv) return csv.error();
        auto done = parse_trial_csv(*csv, s->results_path_);
        if (!done) return done.error();
        int last = 0;
        for (const TrialResult& r : *done)
            if (r.subject == p.subject) last = std::max(last, r.trial);
        while (rp.next < rp.schedule.size() && rp.schedule[rp.next].trial <= last) ++rp.next;
    }
    rp.average_s = p.average_s;
    rp.clock = clock;
    rp.frame_period_ns = frame_period_ns;
    s->description_ = "subject " + std::to_string(p.subject) + ", " + std::to_string(rp.next) + " of " +
                      std::to_string(rp.schedule.size()) + " trials of " + p.schedule + " recorded in " +
                      s->results_path_;
    s->recorder_ = std::make_unique<TrialRecorder>(std::move(rp));
    return s;
}

bool TrialSession::drain() {
    bool ok = true;
    TrialEvent e;
    while (recorder_->poll(e)) {
        switch (e.kind) {
            case TrialEvent::Kind::kStarted: spdlog::info("trials: {}", e.message); break;
            case TrialEvent::Kind::kRefused: spdlog::warn("trials: {}", e.message); break;
            case TrialEvent::Kind::kRecorded: {
                const std::string line = recorded_trial_csv_line(e.trial);
                spdlog::info("trials: {}", e.message);
                if (Result<void> w = append_trial_line(results_path_, line); !w.ok()) {
                    // The line is in the log, whole, to be added by hand.
                    spdlog::error("trials: {}; the line: {}", w.message(), line);
                    ok = false;
                } else {
                    ++recorded_;
                }
                break;
            }
        }
    }
    return ok;
}

}  // namespace teleaid::app
