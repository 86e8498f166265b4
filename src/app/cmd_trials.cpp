// teleaid trials: the paper's experiment protocol (§6.3–6.5) around the product.
//   schedule: a randomised balanced trial schedule (Table 6.3-1) as TOML;
//   report:   per subject and aid condition the mean, sample deviation and 99% range of each
//             measure (Table 6.5-1), whether the ranges overlap, Welch's p, and the figures
//             (6.5-1…6) as one PNG.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.hpp"
#include "options.hpp"
#include "teleaid/display/canvas.hpp"
#include "teleaid/display/font.hpp"
#include "teleaid/display/screen_recorder.hpp"
#include "teleaid/image/atomic_file.hpp"
#include "teleaid/trials/trials.hpp"

namespace teleaid::app {
namespace {

const char* kTrialsHelp =
    "usage: teleaid trials schedule --subjects N [--locations L] [--seed S] [--out FILE.toml]\n"
    "       teleaid trials report --in TRIALS.csv --out-dir DIR\n"
    "schedule: every subject runs each of L start locations (8) once with the aid and once without,\n"
    "  in a random order per subject (the paper's Table 6.3-1); TOML to FILE or stdout.\n"
    "report: reads the trial CSV the service appends to (subject,trial,start_location,aid,time_s,\n"
    "  position_error_cm,orientation_error_deg) and writes DIR/summary.json, DIR/summary.csv and\n"
    "  DIR/summary.png: per subject, aid condition and measure n, mean, s, c = t(0.995, n-1) s/sqrt(n),\n"
    "  low = mean - c, high = mean + c; 'significant' where the two 99% ranges do not overlap (the\n"
    "  paper's rule), and Welch's two-sided p-value.\n";

std::string json_number(double x) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

std::string summary_json(const std::vector<TrialSummary>& rows) {
    std::string out = "[\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const TrialSummary& s = rows[i];
        out += "  {\"subject\": " + std::to_string(s.subject) + ", \"aid\": \"" + (s.aid ? "yes" : "no") +
               "\", \"measure\": \"" + measure_name(s.measure) + "\", \"n\": " + std::to_string(s.n) +
               ", \"mean\": " + json_number(s.mean) + ", \"s\": " + json_number(s.s) + ", \"t\": " + json_number(s.t) +
               ", \"c\": " + json_number(s.c) + ", \"low\": " + json_number(s.low) +
               ", \"high\": " + json_number(s.high) + ", \"significant\": " + (s.significant ? "true" : "false") +
               ", \"welch_p\": " + json_number(s.welch_p) + "}";
        out += i + 1 < rows.size() ? ",\n" : "\n";
    }
    return out + "]\n";
}

std::string summary_csv(const std::vector<TrialSummary>& rows) {
    std::string out = "subject,aid,measure,n,mean,s,t,c,low,high,significant,welch_p\n";
    for (const TrialSummary& s : rows)
        out += std::to_string(s.subject) + "," + (s.aid ? "yes" : "no") + "," + measure_name(s.measure) + "," +
               std::to_string(s.n) + "," + json_number(s.mean) + "," + json_number(s.s) + "," + json_number(s.t) + "," +
               json_number(s.c) + "," + json_number(s.low) + "," + json_number(s.high) + "," +
               (s.significant ? "true" : "false") + "," + json_number(s.welch_p) + "\n";
    return out;
}

const char* measure_title(TrialMeasure m) {
    switch (m) {
        case TrialMeasure::kTimeS: return "task time (s)";
        case TrialMeasure::kPositionErrorCm: return "position error (cm)";
        case TrialMeasure::kOrientationErrorDeg: return "orientation error (deg)";
    }
    return "";
}

// A tick step of 1, 2 or 5 × 10^k giving about five ticks over `span`.
double tick_step(double span) {
    const double raw = span / 5.0;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (const double m : {1.0, 2.0, 5.0, 10.0})
        if (raw <= m * mag) return m * mag;
    return 10.0 * mag;
}

// The paper's figures 6.5-1…6: for each subject (columns) and measure (rows) the mean and 99%
// range with and without the aid, side by side, on a common axis from zero.
Result<void> write_summary_png(const std::string& path, const std::vector<TrialSummary>& rows) {
    std::vector<int> subjects;
    for (const TrialSummary& s : rows)
        if (std::find(subjects.begin(), subjects.end(), s.subject) == subjects.end()) subjects.push_back(s.subject);
    constexpr int kPanelW = 440, kPanelH = 300, kMargin = 20, kHeader = 80;
    const int width = kMargin * 2 + kPanelW * static_cast<int>(subjects.size());
    const int height = kHeader + kMargin + kPanelH * 3;
    std::vector<std::uint8_t> pixels(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4);
    PixelView view{pixels.data(), width, height, width * 4, pixel_format_xrgb8888()};
    Canvas canvas(view);
    const Font font = Font::builtin(2);
    const std::uint32_t white = canvas.pack({255, 255, 255}), black = canvas.pack({0, 0, 0}),
                        grey = canvas.pack({200, 200, 200}), with_aid = canvas.pack({0, 110, 200}),
                        without_aid = canvas.pack({210, 80, 20}), green = canvas.pack({0, 140, 60});
    canvas.fill_rect({0, 0, width, height}, white);
    TextStyle text{black};
    draw_text(canvas, font, kMargin, 12, "teleaid trials: mean and 99% range", text);
    draw_text(canvas, font, kMargin, 12 + font.height() + 6, "x +- t(0.995, n-1) s / sqrt(n)", text);

    for (std::size_t col = 0; col < subjects.size(); ++col) {
        for (int row = 0; row < 3; ++row) {
            const TrialMeasure m = kTrialMeasures[row];
            const TrialSummary* pair[2] = {nullptr, nullptr};  // with, without
            for (const TrialSummary& s : rows)
                if (s.subject == subjects[col] && s.measure == m) pair[s.aid ? 0 : 1] = &s;
            if (!pair[0] || !pair[1]) continue;
            const int x0 = kMargin + static_cast<int>(col) * kPanelW, y0 = kHeader + row * kPanelH;
            canvas.frame_rect({x0 + 4, y0 + 4, kPanelW - 8, kPanelH - 8}, 1, grey);
            draw_text(canvas, font, x0 + 14, y0 + 12,
                      "subject " + std::to_string(subjects[col]) + ": " + measure_title(m), text);
            // Plot area and axis: from 0 (every measure is a time or a magnitude) to the top range.
            const int px = x0 + 80, py = y0 + 40, pw = kPanelW - 120, ph = kPanelH - 120;
            const double top = std::max({pair[0]->high, pair[1]->high, 1e-9}) * 1.1;
            const double step = tick_step(top);
            auto y_of = [&](double v) { return py + ph - (std::max(v, 0.0) / top) * ph; };
            canvas.line({double(px), double(py)}, {double(px), double(py + ph)}, black);
            for (double v = 0.0; v <= top + 1e-12; v += step) {
                const double y = y_of(v);
                canvas.line({double(px - 5), y}, {double(px + pw), y}, v == 0.0 ? black : grey);
                char label[32];
                std::snprintf(label, sizeof label, step < 0.1 ? "%.2f" : step < 1 ? "%.1f" : "%.0f", v);
                draw_text(canvas, font, px - 10 - font.text_width(label), static_cast<int>(y) - font.height() / 2,
                          label, text);
            }
            for (int g = 0; g < 2; ++g) {
                const TrialSummary& s = *pair[g];
                const std::uint32_t colour = g == 0 ? with_aid : without_aid;
                const double cx = px + pw * (g == 0 ? 0.3 : 0.7);
                canvas.thick_line({cx, y_of(s.low)}, {cx, y_of(s.high)}, 3, colour);
                canvas.thick_line({cx - 14, y_of(s.low)}, {cx + 14, y_of(s.low)}, 3, colour);
                canvas.thick_line({cx - 14, y_of(s.high)}, {cx + 14, y_of(s.high)}, 3, colour);
                canvas.fill_rect({static_cast<int>(cx) - 6, static_cast<int>(y_of(s.mean)) - 6, 13, 13}, colour);
                const std::string label = g == 0 ? "with aid" : "without";
                draw_text(canvas, font, static_cast<int>(cx) - font.text_width(label) / 2, py + ph + 8, label,
                          TextStyle{colour});
            }
            char welch[64];
            std::snprintf(welch, sizeof welch, "n %d/%d  Welch p = %.2g", pair[0]->n, pair[1]->n, pair[0]->welch_p);
            draw_text(canvas, font, x0 + 14, py + ph + 32,
                      pair[0]->significant ? "ranges apart: significant" : "ranges overlap",
                      TextStyle{pair[0]->significant ? green : black});
            draw_text(canvas, font, x0 + 14, py + ph + 32 + font.height() + 4, welch, text);
        }
    }
    return write_screen_png(path, view);
}

int schedule(Options& opts) {
    const Result<double> subjects = opts.number("--subjects", 0);
    const Result<double> locations = opts.number("--locations", 8);
    const Result<double> seed = opts.number("--seed", 1);
    const std::string out = opts.value("--out");
    for (const Result<double>* r : {&subjects, &locations, &seed})
        if (!r->ok()) {
            std::fprintf(stderr, "teleaid trials schedule: %s\n", r->message().c_str());
            return 2;
        }
    auto whole = [](double x, double lo, double hi) { return x == std::floor(x) && x >= lo && x <= hi; };
    if (!whole(*subjects, 1, 1000) || !whole(*locations, 1, 1000) || !whole(*seed, 0, 9.007199254740992e15)) {
        std::fprintf(stderr,
                     "teleaid trials schedule: --subjects and --locations are whole numbers 1..1000, "
                     "--seed a whole number >= 0\n");
        return 2;
    }
    if (const auto rest = opts.rest(); !rest.empty()) {
        std::fprintf(stderr, "teleaid trials schedule: unexpected '%s'\n", rest[0].c_str());
        return 2;
    }
    const auto seed_value = static_cast<std::uint64_t>(*seed);
    const std::string toml = trial_schedule_toml(
        make_trial_schedule(static_cast<int>(*subjects), static_cast<int>(*locations), seed_value), seed_value);
    if (out.empty()) {
        std::fputs(toml.c_str(), stdout);
        return 0;
    }
    if (const Result<void> w = write_file_atomically(out, toml); !w.ok()) {
        std::fprintf(stderr, "teleaid trials schedule: %s\n", w.message().c_str());
        return 1;
    }
    return 0;
}

int report(Options& opts) {
    const std::string in = opts.value("--in");
    const std::string dir = opts.value("--out-dir", opts.value("--out"));
    if (in.empty() || dir.empty() || !opts.rest().empty()) {
        std::fputs(kTrialsHelp, stderr);
        return 2;
    }
    const Result<std::string> text = read_whole_file(in);
    if (!text.ok()) {
        std::fprintf(stderr, "teleaid trials report: %s\n", text.message().c_str());
        return 1;
    }
    const auto results = parse_trial_csv(*text, in);
    if (!results.ok()) {
        std::fprintf(stderr, "teleaid trials report: %s\n", results.message().c_str());
        return 1;
    }
    const auto summary = summarise_trials(*results);
    if (!summary.ok()) {
        std::fprintf(stderr, "teleaid trials report: %s: %s\n", in.c_str(), summary.message().c_str());
        return 1;
    }
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        std::fprintf(stderr, "teleaid trials report: %s: cannot create: %s\n", dir.c_str(), ec.message().c_str());
        return 1;
    }
    for (const Result<void>& w : {write_file_atomically(dir + "/summary.json", summary_json(*summary)),
                                  write_file_atomically(dir + "/summary.csv", summary_csv(*summary)),
                                  write_summary_png(dir + "/summary.png", *summary)})
        if (!w.ok()) {
            std::fprintf(stderr, "teleaid trials report: %s\n", w.message().c_str());
            return 1;
        }
    std::fprintf(stderr, "teleaid trials report: %zu trials, %zu summary rows in %s\n", results->size(),
                 summary->size(), dir.c_str());
    return 0;
}

}  // namespace

int cmd_trials(int argc, char** argv) {
    const std::string verb = argc > 0 ? argv[0] : "";
    if (verb == "--help" || verb == "-h") {
        std::fputs(kTrialsHelp, stdout);
        return 0;
    }
    Options opts(argc - 1, argv + 1);
    if (opts.printed_help(kTrialsHelp)) return 0;
    if (verb == "schedule") return schedule(opts);
    if (verb == "report") return report(opts);
    std::fprintf(stderr, "teleaid trials: %s (schedule or report)\n\n%s",
                 verb.empty() ? "no verb" : ("unknown '" + verb + "'").c_str(), kTrialsHelp);
    return 2;
}

}  // namespace teleaid::app
