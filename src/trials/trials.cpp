#include "teleaid/trials/trials.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <sstream>

#include <toml++/toml.h>
#include <boost/math/distributions/students_t.hpp>

namespace teleaid {
namespace {

// A uniform index in [0, n) from the engine's raw output (rejection sampling, so the schedule is
// the same with every standard library: std::uniform_int_distribution's algorithm is not fixed).
std::size_t uniform_index(std::mt19937_64& rng, std::size_t n) {
    const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                                std::numeric_limits<std::uint64_t>::max() % static_cast<std::uint64_t>(n);
    std::uint64_t x = 0;
    do x = rng();
    while (x >= limit);
    return static_cast<std::size_t>(x % n);
}

std::string line_error(const std::string& source, std::size_t line, const std::string& what) {
    return source + ":" + std::to_string(line) + ": " + what;
}

// Splits one CSV line at commas (the trial file has no quoted fields), trimming spaces and a
// trailing '\r'.
std::vector<std::string> split_csv(std::string_view line) {
    std::vector<std::string> out;
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = line.find(',', start);
        std::string_view cell =
            line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
        while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
        while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t' || cell.back() == '\r'))
            cell.remove_suffix(1);
        out.emplace_back(cell);
        if (comma == std::string_view::npos) break;
        start = comma + 1;
    }
    return out;
}

bool parse_int(const std::string& s, int& out) {
    const char* end = s.data() + s.size();
    auto [p, ec] = std::from_chars(s.data(), end, out);
    return ec == std::errc() && p == end;
}

bool parse_finite(const std::string& s, double& out) {
    if (s.empty()) return false;
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return end == s.c_str() + s.size() && std::isfinite(out);
}

double value_of(const TrialResult& r, TrialMeasure m) {
    switch (m) {
        case TrialMeasure::kTimeS: return r.time_s;
        case TrialMeasure::kPositionErrorCm: return r.position_error_cm;
        case TrialMeasure::kOrientationErrorDeg: return r.orientation_error_deg;
    }
    return 0.0;
}

}  // namespace

std::vector<ScheduledTrial> make_trial_schedule(int subjects, int locations, std::uint64_t seed) {
    std::vector<ScheduledTrial> out;
    std::mt19937_64 rng(seed);
    for (int subject = 1; subject <= subjects; ++subject) {
        std::vector<ScheduledTrial> trials;
        for (int location = 1; location <= locations; ++location)
            for (const bool aid : {true, false}) trials.push_back(ScheduledTrial{subject, 0, location, aid});
        for (std::size_t i = trials.size(); i > 1; --i) std::swap(trials[i - 1], trials[uniform_index(rng, i)]);
        for (std::size_t i = 0; i < trials.size(); ++i) {
            trials[i].trial = static_cast<int>(i) + 1;
            out.push_back(trials[i]);
        }
    }
    return out;
}

std::string trial_schedule_toml(const std::vector<ScheduledTrial>& schedule, std::uint64_t seed) {
    std::ostringstream os;
    os << "# teleaid trial schedule (paper §6.3): each subject runs every start location once with the\n"
          "# aid and once without, in a random order. Made by `teleaid trials schedule --seed "
       << seed << "`.\n";
    for (const ScheduledTrial& t : schedule)
        os << "\n[[trial]]\nsubject = " << t.subject << "\ntrial = " << t.trial
           << "\nstart_location = " << t.start_location << "\naid = " << (t.aid ? "true" : "false") << "\n";
    return os.str();
}

Result<std::vector<ScheduledTrial>> read_trial_schedule(std::string_view toml_text, const std::string& source_name) {
    toml::table root;
    try {
        root = toml::parse(toml_text, source_name);
    } catch (const toml::parse_error& e) {
        return make_error(line_error(source_name, e.source().begin.line, std::string(e.description())));
    }
    const toml::array* trials = root["trial"].as_array();
    if (!trials || trials->empty()) return make_error(source_name + ": no [[trial]] tables");
    std::vector<ScheduledTrial> out;
    for (const toml::node& node : *trials) {
        const toml::table* t = node.as_table();
        const std::size_t line = node.source().begin.line;
        if (!t) return make_error(line_error(source_name, line, "trial: not a table"));
        ScheduledTrial s;
        for (auto [key, value] : *t) {
            const std::string k(key.str());
            if (k == "aid") {
                if (!value.is_boolean())
                    return make_error(line_error(source_name, value.source().begin.line, "aid: not true or false"));
                s.aid = *value.value<bool>();
                continue;
            }
            int* field = k == "subject"          ? &s.subject
                         : k == "trial"          ? &s.trial
                         : k == "start_location" ? &s.start_location
                                                 : nullptr;
            if (!field)
                return make_error(line_error(source_name, value.source().begin.line, "trial: unknown key '" + k + "'"));
            const auto v = value.value<std::int64_t>();
            if (!value.is_integer() || !v || *v < 1 || *v > 1'000'000)
                return make_error(line_error(source_name, value.source().begin.line, k + ": not a whole number ≥ 1"));
            *field = static_cast<int>(*v);
        }
        for (const auto& [name, v] :
             {std::pair{"subject", s.subject}, {"trial", s.trial}, {"start_location", s.start_location}})
            if (v == 0) return make_error(line_error(source_name, line, std::string("trial: ") + name + " missing"));
        out.push_back(s);
    }
    return out;
}

std::string trial_csv_line(const TrialResult& r) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%d,%d,%d,%s,%.17g,%.17g,%.17g", r.subject, r.trial, r.start_location,
                  r.aid ? "yes" : "no", r.time_s, r.position_error_cm, r.orientation_error_deg);
    return buf;
}

Result<std::vector<TrialResult>> parse_trial_csv(std::string_view text, const std::string& source_name) {
    static constexpr std::array<const char*, 7> kColumns = {
        "subject", "trial", "start_location", "aid", "time_s", "position_error_cm", "orientation_error_deg"};
    std::vector<TrialResult> out;
    std::array<std::size_t, kColumns.size()> column{};
    std::size_t line_no = 0, start = 0;
    bool have_header = false;
    while (start < text.size()) {
        const std::size_t nl = text.find('\n', start);
        const std::string_view line =
            text.substr(start, nl == std::string_view::npos ? std::string_view::npos : nl - start);
        start = nl == std::string_view::npos ? text.size() : nl + 1;
        ++line_no;
        if (line.empty() || line == "\r" || line.front() == '#') continue;
        const std::vector<std::string> cells = split_csv(line);
        if (!have_header) {
            for (std::size_t c = 0; c < kColumns.size(); ++c) {
                const auto it = std::find(cells.begin(), cells.end(), kColumns[c]);
                if (it == cells.end())
                    return make_error(
                        line_error(source_name, line_no, std::string("header: no column '") + kColumns[c] + "'"));
                column[c] = static_cast<std::size_t>(it - cells.begin());
            }
            have_header = true;
            continue;
        }
        auto cell = [&](std::size_t c) -> const std::string* {
            return column[c] < cells.size() ? &cells[column[c]] : nullptr;
        };
        TrialResult r;
        int* ints[] = {&r.subject, &r.trial, &r.start_location};
        for (std::size_t c = 0; c < 3; ++c) {
            const std::string* v = cell(c);
            if (!v) return make_error(line_error(source_name, line_no, std::string(kColumns[c]) + ": missing"));
            if (!parse_int(*v, *ints[c]) || *ints[c] < 1)
                return make_error(line_error(source_name, line_no,
                                             std::string(kColumns[c]) + ": not a whole number ≥ 1: '" + *v + "'"));
        }
        const std::string* aid = cell(3);
        if (!aid) return make_error(line_error(source_name, line_no, "aid: missing"));
        if (*aid == "yes" || *aid == "true" || *aid == "1")
            r.aid = true;
        else if (*aid == "no" || *aid == "false" || *aid == "0")
            r.aid = false;
        else
            return make_error(line_error(source_name, line_no, "aid: not yes or no: '" + *aid + "'"));
        double* reals[] = {&r.time_s, &r.position_error_cm, &r.orientation_error_deg};
        for (std::size_t c = 4; c < kColumns.size(); ++c) {
            const std::string* v = cell(c);
            if (!v) return make_error(line_error(source_name, line_no, std::string(kColumns[c]) + ": missing"));
            if (!parse_finite(*v, *reals[c - 4]) || *reals[c - 4] < 0.0)
                return make_error(
                    line_error(source_name, line_no, std::string(kColumns[c]) + ": not a number ≥ 0: '" + *v + "'"));
        }
        out.push_back(r);
    }
    if (!have_header) return make_error(source_name + ": empty (no header line)");
    return out;
}

const char* measure_name(TrialMeasure m) {
    switch (m) {
        case TrialMeasure::kTimeS: return "time_s";
        case TrialMeasure::kPositionErrorCm: return "position_error_cm";
        case TrialMeasure::kOrientationErrorDeg: return "orientation_error_deg";
    }
    return "?";
}

double student_t_quantile(double p, double dof) {
    return boost::math::quantile(boost::math::students_t_distribution<double>(dof), p);
}

double welch_p_value(double mean_a, double s_a, int n_a, double mean_b, double s_b, int n_b) {
    const double va = s_a * s_a / n_a, vb = s_b * s_b / n_b;
    const double se2 = va + vb;
    if (!(se2 > 0.0)) return mean_a == mean_b ? 1.0 : 0.0;
    const double t = (mean_a - mean_b) / std::sqrt(se2);
    // Welch–Satterthwaite degrees of freedom.
    const double dof = se2 * se2 / (va * va / (n_a - 1) + vb * vb / (n_b - 1));
    const boost::math::students_t_distribution<double> dist(dof);
    return 2.0 * boost::math::cdf(boost::math::complement(dist, std::abs(t)));
}

Result<std::vector<TrialSummary>> summarise_trials(const std::vector<TrialResult>& results) {
    std::map<int, std::array<std::vector<const TrialResult*>, 2>> by_subject;  // [0] with aid, [1] without
    for (const TrialResult& r : results) by_subject[r.subject][r.aid ? 0 : 1].push_back(&r);
    std::vector<TrialSummary> out;
    for (const auto& [subject, groups] : by_subject) {
        for (int g = 0; g < 2; ++g)
            if (groups[static_cast<std::size_t>(g)].size() < 2)
                return make_error(
                    "subject " + std::to_string(subject) + (g == 0 ? ", with the aid" : ", without the aid") + ": " +
                    std::to_string(groups[static_cast<std::size_t>(g)].size()) + " trial(s); a range needs at least 2");
        for (const TrialMeasure m : kTrialMeasures) {
            TrialSummary pair[2];
            for (int g = 0; g < 2; ++g) {
                const auto& trials = groups[static_cast<std::size_t>(g)];
                TrialSummary& s = pair[g];
                s.subject = subject;
                s.aid = g == 0;
                s.measure = m;
                s.n = static_cast<int>(trials.size());
                double sum = 0.0;
                for (const TrialResult* r : trials) sum += value_of(*r, m);
                s.mean = sum / s.n;
                double ss = 0.0;
                for (const TrialResult* r : trials) ss += (value_of(*r, m) - s.mean) * (value_of(*r, m) - s.mean);
                s.s = std::sqrt(ss / (s.n - 1));
                s.t = student_t_quantile(0.995, s.n - 1);
                s.c = s.t * s.s / std::sqrt(static_cast<double>(s.n));
                s.low = s.mean - s.c;
                s.high = s.mean + s.c;
            }
            const bool apart = pair[0].high < pair[1].low || pair[1].high < pair[0].low;
            const double p = welch_p_value(pair[0].mean, pair[0].s, pair[0].n, pair[1].mean, pair[1].s, pair[1].n);
            for (TrialSummary& s : pair) {
                s.significant = apart;
                s.welch_p = p;
                out.push_back(s);
            }
        }
    }
    return out;
}

}  // namespace teleaid
