// The harness's picture (PNG, drawn with the project's own RGB drawing and PNG writer, so no
// plotting package is needed): above, the latency distribution of each stage as a CDF on a
// log time axis with the tail stretched (0, 50, 90, 99, 99.9 %); below, every frame's end to
// end, vision, compose and queue time against the frame index, with dropped frames marked.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "teleaid/image/draw.hpp"
#include "teleaid/image/png_writer.hpp"
#include "teleaid/result.hpp"

namespace teleaid::bench {

struct PlotSeries {
    std::string name;
    Rgb colour;
    std::vector<double> values_us;  // per frame (NaN: frame did not reach it)
};

struct PlotInput {
    std::string title;
    std::vector<PlotSeries> cdf;       // one curve each
    std::vector<PlotSeries> timeline;  // one line each, same frame index
    std::vector<int> dropped_at;       // frame indices shown right after a gap in the sequence
    double target_us = 0.0;            // drawn as a dashed line (0: none)
    int warmup = 0;                    // the first frames, left out of the CDF: shaded
};

namespace plot_detail {

constexpr int kWidth = 1400, kHeight = 1120;
constexpr int kLeft = 110, kRight = 1150;  // plot area; the legend is right of it
constexpr int kCdfTop = 80, kCdfBottom = 570;
constexpr int kTimeTop = 660, kTimeBottom = 1060;
constexpr Rgb kAxis{40, 40, 40}, kGrid{215, 215, 215}, kTarget{200, 0, 0};

inline std::string duration_label(double us) {
    char buf[32];
    if (us >= 1000.0)
        std::snprintf(buf, sizeof buf, "%gms", us / 1000.0);
    else
        std::snprintf(buf, sizeof buf, "%gus", us);
    return buf;
}

inline void dashed_line(RgbImage& img, double x0, double y0, double x1, double y1, Rgb c) {
    const double len = std::hypot(x1 - x0, y1 - y0);
    const int dashes = std::max(1, static_cast<int>(len / 12.0));
    for (int i = 0; i < dashes; ++i) {
        const double a = static_cast<double>(i) / dashes, b = (i + 0.5) / dashes;
        draw_line(img, x0 + a * (x1 - x0), y0 + a * (y1 - y0), x0 + b * (x1 - x0), y0 + b * (y1 - y0), c, 2);
    }
}

inline void frame_box(RgbImage& img, int top, int bottom) {
    draw_line(img, kLeft, top, kRight, top, kAxis);
    draw_line(img, kLeft, bottom, kRight, bottom, kAxis);
    draw_line(img, kLeft, top, kLeft, bottom, kAxis);
    draw_line(img, kRight, top, kRight, bottom, kAxis);
}

inline double nice_ceiling(double v) {
    if (!(v > 0.0)) return 1.0;
    const double decade = std::pow(10.0, std::floor(std::log10(v)));
    for (double m : {1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0})
        if (m * decade >= v) return m * decade;
    return 10.0 * decade;
}

// The CDF's axes: x = log10(µs) over whole decades, y = −log10(1 − p) (the tail stretched).
struct CdfAxes {
    double x_lo, x_hi, y_hi;
    double x(double us) const { return kLeft + (std::log10(us) - x_lo) / (x_hi - x_lo) * (kRight - kLeft); }
    double y(double tail) const { return kCdfBottom - std::min(tail, y_hi) / y_hi * (kCdfBottom - kCdfTop); }
};

// Each CDF series' finite positive values, sorted; the axes that hold them all (and the target).
inline CdfAxes sort_cdf_values(const PlotInput& in, std::vector<std::vector<double>>& sorted) {
    double lo = INFINITY, hi = 0.0;
    std::size_t n_max = 1;
    for (const PlotSeries& s : in.cdf) {
        std::vector<double> v;
        for (double x : s.values_us)
            if (std::isfinite(x) && x > 0.0) v.push_back(x);
        std::sort(v.begin(), v.end());
        if (!v.empty()) {
            lo = std::min(lo, v.front());
            hi = std::max(hi, v.back());
            n_max = std::max(n_max, v.size());
        }
        sorted.push_back(std::move(v));
    }
    if (!(hi > 0.0)) {
        lo = 1.0;
        hi = 1000.0;
    }
    if (in.target_us > 0.0) hi = std::max(hi, in.target_us);
    const double x_lo = std::floor(std::log10(std::max(lo, 0.1))),
                 x_hi = std::max(x_lo + 1.0, std::ceil(std::log10(hi)));
    const double y_hi = std::clamp(std::log10(static_cast<double>(n_max)), 1.0, 4.0);
    return {x_lo, x_hi, y_hi};
}

// The CDF's grid: 1, 2, 5 per decade of time, and the percentiles 0 … 99.99 % that fit.
inline void draw_cdf_grid(RgbImage& img, const CdfAxes& ax) {
    const bool label_sub_decades = ax.x_hi - ax.x_lo <= 3.0;  // else 2 and 5 get a grid line only
    for (double d = ax.x_lo; d <= ax.x_hi + 1e-9; d += 1.0) {
        for (double m : {1.0, 2.0, 5.0}) {
            const double us = m * std::pow(10.0, d);
            if (std::log10(us) > ax.x_hi + 1e-9) break;
            const double x = ax.x(us);
            draw_line(img, x, kCdfTop, x, kCdfBottom, kGrid);
            if (m != 1.0 && !label_sub_decades) continue;
            const std::string label = duration_label(us);
            draw_text(img, static_cast<int>(x) - text_width(label, 2) / 2, kCdfBottom + 8, label, kAxis, 2);
        }
    }
    struct Tick {
        double p;
        const char* label;
    };
    for (const Tick t : {Tick{0.0, "0%"}, Tick{0.5, "50%"}, Tick{0.9, "90%"}, Tick{0.99, "99%"}, Tick{0.999, "99.9%"},
                         Tick{0.9999, "99.99%"}}) {
        const double tail = -std::log10(1.0 - t.p);
        if (tail > ax.y_hi + 1e-9) break;
        const double y = ax.y(tail);
        draw_line(img, kLeft, y, kRight, y, kGrid);
        draw_text(img, kLeft - 8 - text_width(t.label, 2), static_cast<int>(y) - 7, t.label, kAxis, 2);
    }
}

// One stage's CDF as steps (flat between samples) and its legend entry, the s-th.
inline void draw_cdf_curve(RgbImage& img, const CdfAxes& ax, const PlotSeries& series, const std::vector<double>& v,
                           std::size_t s) {
    const double n = static_cast<double>(v.size());
    double px = NAN, py = NAN;
    for (std::size_t i = 0; i < v.size(); ++i) {
        const double p = static_cast<double>(i) / n;
        const double x = ax.x(v[i]), y = ax.y(-std::log10(1.0 - p));
        if (std::isfinite(px)) {
            draw_line(img, px, py, x, py, series.colour, 2);  // a step: the CDF is flat between samples
            draw_line(img, x, py, x, y, series.colour, 2);
        }
        px = x;
        py = y;
    }
    if (std::isfinite(px)) draw_line(img, px, py, px, ax.y(ax.y_hi), series.colour, 2);
    const int ly = kCdfTop + 10 + static_cast<int>(s) * 26;
    draw_line(img, kRight + 16, ly + 7, kRight + 46, ly + 7, series.colour, 3);
    // A stage this mode never runs (TRACK has no whole-image threshold) has no curve.
    draw_text(img, kRight + 54, ly, v.empty() ? series.name + " (0)" : series.name, kAxis, 2);
}

// The upper panel: the latency distribution of each stage.
inline void draw_cdf_panel(RgbImage& img, const PlotInput& in) {
    std::vector<std::vector<double>> sorted;
    const CdfAxes ax = sort_cdf_values(in, sorted);
    draw_cdf_grid(img, ax);
    draw_text(img, kLeft, kCdfTop - 22, "latency CDF per stage (time axis log; percentile axis stretched at the tail)",
              kAxis, 2);
    if (in.target_us > 0.0) dashed_line(img, ax.x(in.target_us), kCdfTop, ax.x(in.target_us), kCdfBottom, kTarget);
    for (std::size_t s = 0; s < in.cdf.size(); ++s) draw_cdf_curve(img, ax, in.cdf[s], sorted[s], s);
    frame_box(img, kCdfTop, kCdfBottom);
}

// The time series' axes: y linear µs up to y_max (clipped above), x the frame index.
struct TimeAxes {
    double y_max, x_span;
    double x(double i) const { return kLeft + i / x_span * (kRight - kLeft); }
    double y(double us) const { return kTimeBottom - std::min(us, y_max) / y_max * (kTimeBottom - kTimeTop); }
};

inline TimeAxes time_axes(const PlotInput& in) {
    std::size_t frames = 0;
    std::vector<double> all;  // after the warm-up: the scale is the steady state's
    for (const PlotSeries& s : in.timeline) {
        frames = std::max(frames, s.values_us.size());
        for (std::size_t i = static_cast<std::size_t>(std::max(0, in.warmup)); i < s.values_us.size(); ++i)
            if (std::isfinite(s.values_us[i])) all.push_back(s.values_us[i]);
    }
    std::sort(all.begin(), all.end());
    double y_max = all.empty() ? 1000.0 : all.back();
    // Keep the body readable: one outlier far above the p99.9 is drawn at the top, clipped.
    if (!all.empty()) y_max = std::min(y_max, 2.0 * all[static_cast<std::size_t>(0.999 * (all.size() - 1))]);
    if (in.target_us > 0.0) y_max = std::max(y_max, in.target_us * 1.1);
    y_max = nice_ceiling(y_max);
    return {y_max, std::max<double>(1.0, static_cast<double>(frames) - 1.0)};
}

// The time series' grid and labels, the warm-up shaded, the target, the drops.
inline void draw_time_grid(RgbImage& img, const TimeAxes& ax, const PlotInput& in) {
    for (int k = 0; k <= 5; ++k) {
        const double us = ax.y_max * k / 5.0;
        const double y = ax.y(us);
        draw_line(img, kLeft, y, kRight, y, kGrid);
        const std::string label = duration_label(us);
        draw_text(img, kLeft - 8 - text_width(label, 2), static_cast<int>(y) - 7, label, kAxis, 2);
    }
    for (int k = 0; k <= 10; ++k) {
        const double i = ax.x_span * k / 10.0;
        const std::string label = std::to_string(static_cast<long>(std::lround(i)));
        const double x = ax.x(i);
        draw_line(img, x, kTimeBottom, x, kTimeBottom + 5, kAxis);
        draw_text(img, static_cast<int>(x) - text_width(label, 2) / 2, kTimeBottom + 10, label, kAxis, 2);
    }
    draw_text(img, kLeft, kTimeTop - 22, "per frame (x: frame shown; red ticks: a frame dropped before it)", kAxis, 2);
    if (in.warmup > 0) {
        const int x1 = static_cast<int>(ax.x(in.warmup - 0.5));
        for (int y = kTimeTop + 1; y < kTimeBottom; ++y)
            for (int x = kLeft + 1; x < std::min(x1, kRight); ++x) {
                std::uint8_t* p = img.at(x, y);
                p[0] = p[1] = p[2] = 235;
            }
        draw_text(img, kLeft + 4, kTimeTop + 4, "warm-up", kAxis, 1);
    }
    if (in.target_us > 0.0) dashed_line(img, kLeft, ax.y(in.target_us), kRight, ax.y(in.target_us), kTarget);
    for (int i : in.dropped_at) {
        const double x = ax.x(i);
        draw_line(img, x, kTimeBottom - 14, x, kTimeBottom, kTarget, 2);
    }
}

// One time series as a line (broken where a frame did not reach it, crosses where clipped) and
// its legend entry, the s-th.
inline void draw_time_line(RgbImage& img, const TimeAxes& ax, const PlotSeries& series, std::size_t s) {
    double px = NAN, py = NAN;
    for (std::size_t i = 0; i < series.values_us.size(); ++i) {
        const double v = series.values_us[i];
        if (!std::isfinite(v)) {
            px = NAN;
            continue;
        }
        const double x = ax.x(static_cast<double>(i)), y = ax.y(v);
        if (std::isfinite(px))
            draw_line(img, px, py, x, y, series.colour);
        else
            put_pixel(img, static_cast<int>(x), static_cast<int>(y), series.colour);
        if (v > ax.y_max) draw_cross(img, x, y + 4, 3, kTarget);
        px = x;
        py = y;
    }
    const int ly = kTimeTop + 10 + static_cast<int>(s) * 26;
    draw_line(img, kRight + 16, ly + 7, kRight + 46, ly + 7, series.colour, 3);
    draw_text(img, kRight + 54, ly, series.name, kAxis, 2);
}

// The lower panel: every frame's times against its index.
inline void draw_time_panel(RgbImage& img, const PlotInput& in) {
    const TimeAxes ax = time_axes(in);
    draw_time_grid(img, ax, in);
    for (std::size_t s = 0; s < in.timeline.size(); ++s) draw_time_line(img, ax, in.timeline[s], s);
    frame_box(img, kTimeTop, kTimeBottom);
    if (in.target_us > 0.0) {
        const std::string label = "target " + duration_label(in.target_us);
        dashed_line(img, kRight + 16, kTimeBottom - 30, kRight + 46, kTimeBottom - 30, kTarget);
        draw_text(img, kRight + 54, kTimeBottom - 37, label, kTarget, 2);
    }
}

}  // namespace plot_detail

inline Result<void> write_plot(const std::string& path, const PlotInput& in) {
    using namespace plot_detail;
    RgbImage img(kWidth, kHeight, 255);
    draw_text(img, kLeft, 18, in.title, kAxis, 2);
    draw_cdf_panel(img, in);
    draw_time_panel(img, in);
    return write_png(path, img);
}

}  // namespace teleaid::bench
