#include "teleaid/config/config.hpp"
#include "config_reader.hpp"
#include "sections.hpp"

#include <cassert>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <string_view>

#include <toml++/toml.h>

#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/input_file.hpp"

namespace teleaid {
using namespace config_detail;

namespace {

constexpr std::size_t kMaxConfigBytes = 1u << 20;

void read_camera(Reader& r, const Section& s, CameraModel& cam) {
    r.only_keys(s, {"width", "height", "fx", "fy", "cx", "cy", "distortion"});
    r.integer(s, "width", cam.width, 16, 8192);
    r.integer(s, "height", cam.height, 16, 8192);
    r.number(s, "fx", cam.fx, kPositive);
    r.number(s, "fy", cam.fy, kPositive);
    r.number(s, "cx", cam.cx, kAny);
    r.number(s, "cy", cam.cy, kAny);
    r.numbers(s, "distortion", cam.distortion.data(), cam.distortion.size(), kAny);
    if (r.failed()) return;
    // The principal point must lie on the sensor (pixel centres run 0..width-1).
    const Range cx_range{-0.5, cam.width - 0.5};
    const Range cy_range{-0.5, cam.height - 0.5};
    if (!cx_range.contains(cam.cx))
        r.fail_key(r.line_of(s, s.get("cx") ? "cx" : "width"), s, "cx",
                   "must be " + cx_range.describe() + " for width " + std::to_string(cam.width) + ", got " +
                       format_number(cam.cx));
    if (!cy_range.contains(cam.cy))
        r.fail_key(r.line_of(s, s.get("cy") ? "cy" : "height"), s, "cy",
                   "must be " + cy_range.describe() + " for height " + std::to_string(cam.height) + ", got " +
                       format_number(cam.cy));
}

void read_target(Reader& r, const Section& s, TargetModel& target) {
    r.only_keys(s, {"ring_outer_diameter_mm", "ring_inner_diameter_mm", "card_margin_mm", "points_mm"});
    r.number(s, "ring_outer_diameter_mm", target.ring_outer_diameter_mm, kPositive);
    r.number(s, "ring_inner_diameter_mm", target.ring_inner_diameter_mm, kPositive);
    r.number(s, "card_margin_mm", target.card_margin_mm, kPositive);
    if (const toml::node* n = s.get("points_mm"); n && !r.failed()) {
        const auto* arr = n->as_array();
        if (!arr) {
            r.fail_key(Reader::line_of(*n), s, "points_mm",
                       "expected an array of 5 [x, y, z] arrays, got " + std::string(type_name(n->type())));
        } else if (arr->size() != static_cast<std::size_t>(kTargetPoints)) {
            r.fail_key(Reader::line_of(*n), s, "points_mm",
                       "expected exactly 5 points [x, y, z], got " + std::to_string(arr->size()));
        } else {
            std::array<Eigen::Vector3d, kTargetPoints> points;
            for (int i = 0; i < kTargetPoints && !r.failed(); ++i) {
                double xyz[3] = {};
                if (r.read_numbers((*arr)[static_cast<std::size_t>(i)], s, "points_mm", xyz, 3, kAny,
                                   "point " + std::to_string(i + 1) + ": "))
                    points[static_cast<std::size_t>(i)] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
            }
            if (!r.failed()) target.points_mm = points;
        }
    }
    if (r.failed()) return;
    if (target.ring_inner_diameter_mm >= target.ring_outer_diameter_mm)
        r.fail_key(r.line_of(s, s.get("ring_inner_diameter_mm") ? "ring_inner_diameter_mm" : "ring_outer_diameter_mm"),
                   s, "ring_inner_diameter_mm",
                   "must be smaller than ring_outer_diameter_mm (" + format_number(target.ring_outer_diameter_mm) +
                       "), got " + format_number(target.ring_inner_diameter_mm));
    else if (!s.get("card_margin_mm"))
        target.card_margin_mm = std::max(target.card_margin_mm, target.ring_outer_radius_mm());  // larger rings
    else if (target.card_margin_mm < target.ring_outer_radius_mm())
        r.fail_key(r.line_of(s, "card_margin_mm"), s, "card_margin_mm",
                   "the card must hold the rings: at least the outer radius (" +
                       format_number(target.ring_outer_radius_mm()) + "), got " + format_number(target.card_margin_mm));
}

void read_threshold(Reader& r, const Section& s, ThresholdParams& p) {
    r.only_keys(s, {"tile_px", "min_contrast", "noise_factor", "threshold_offset", "hysteresis_sigmas",
                    "hysteresis_max_fraction"});
    r.integer(s, "tile_px", p.tile_px, 4, 64);
    r.integer(s, "min_contrast", p.min_contrast, 1, 255);
    r.number(s, "noise_factor", p.noise_factor, Range{0.0, 100.0});
    r.integer(s, "threshold_offset", p.threshold_offset, -128, 127);
    r.number(s, "hysteresis_sigmas", p.hysteresis_sigmas, Range{0.0, 20.0});
    r.number(s, "hysteresis_max_fraction", p.hysteresis_max_fraction, Range{0.0, 0.5});
}

void read_components(Reader& r, const Section& s, ComponentParams& p) {
    r.only_keys(s, {"min_ring_area_px"});
    r.integer(s, "min_ring_area_px", p.min_ring_area_px, 1, 1 << 26);
}

void read_ccc(Reader& r, const Section& s, CccParams& p) {
    r.only_keys(
        s, {"min_hole_area_px", "max_blob_area_px", "min_blob_bump", "centroid_tolerance_px", "centroid_tolerance_rel",
            "min_area_ratio", "max_area_ratio", "ellipse_fill_tolerance", "rays", "max_ratio_deviation",
            "max_degeneracy", "min_inner_fit_px", "max_candidates", "symmetry_candidates", "time_budget_ms"});
    r.integer(s, "min_hole_area_px", p.min_hole_area_px, 1, 1 << 26);
    r.integer(s, "max_blob_area_px", p.max_blob_area_px, 0, 1 << 26);
    r.number(s, "min_blob_bump", p.min_blob_bump, Range{0.0, 1.0, true});
    r.number(s, "centroid_tolerance_px", p.centroid_tolerance_px, kNonNegative);
    r.number(s, "centroid_tolerance_rel", p.centroid_tolerance_rel, kNonNegative);
    r.number(s, "min_area_ratio", p.min_area_ratio, kPositive);
    r.number(s, "max_area_ratio", p.max_area_ratio, kPositive);
    r.number(s, "ellipse_fill_tolerance", p.ellipse_fill_tolerance, Range{0.0, 1.0, true});
    r.integer(s, "rays", p.rays, CccParams::kMinRays, CccParams::kMaxRays);
    if (!r.failed() && p.rays > CccParams::kMaxProfileRays && s.get("rays"))
        r.warn_key(r.line_of(s, "rays"), s, "rays",
                   "above " + std::to_string(CccParams::kMaxProfileRays) +
                       " the CCCs ACQUIRE finds keep no ray profile, so the first TRACK frame searches windows instead "
                       "of refining from it");
    r.number(s, "max_ratio_deviation", p.max_ratio_deviation, kPositive);
    r.number(s, "max_degeneracy", p.max_degeneracy, kPositive);
    r.number(s, "min_inner_fit_px", p.min_inner_fit_px, kNonNegative);
    // Ranges that keep a frame's worst case within 2x of the 10 ms design bound (README, "A frame's
    // worst case"): the budget is the bound; the candidate counts bound the work inside it.
    r.integer(s, "max_candidates", p.max_candidates, 1, 128);
    r.integer(s, "symmetry_candidates", p.symmetry_candidates, 0, 48);
    r.number(s, "time_budget_ms", p.time_budget_ms, Range{1.0, 20.0, false});
    if (!r.failed() && p.min_area_ratio >= p.max_area_ratio)
        r.fail_key(r.line_of(s, s.get("max_area_ratio") ? "max_area_ratio" : "min_area_ratio"), s, "max_area_ratio",
                   "must be greater than min_area_ratio (" + format_number(p.min_area_ratio) + "), got " +
                       format_number(p.max_area_ratio));
}

void read_target_match(Reader& r, const Section& s, TargetParams& p) {
    r.only_keys(s, {"p5_tolerance_rel", "max_reprojection_rms_px", "max_size_mismatch"});
    r.number(s, "p5_tolerance_rel", p.p5_tolerance_rel, kPositive);
    r.number(s, "max_reprojection_rms_px", p.max_reprojection_rms_px, kPositive);
    r.number(s, "max_size_mismatch", p.max_size_mismatch, kPositive);
}

void read_pose(Reader& r, const Section& s, PoseParams& p) {
    r.only_keys(s, {"max_iterations"});
    r.integer(s, "max_iterations", p.max_iterations, 1, 1000);
}

void read_pose_error(Reader& r, const Section& s, Config& cfg) {
    r.only_keys(s, {"mode", "tool_camera_translation_mm", "tool_camera_rotation_deg"});
    std::string mode;
    r.string(s, "mode", mode);
    if (!mode.empty() || s.get("mode")) {
        if (mode == "exact") {
            cfg.pose_error_mode = PoseErrorMode::exact;
        } else if (mode == "paper") {
            cfg.pose_error_mode = PoseErrorMode::paper;
        } else {
            r.fail_key(r.line_of(s, "mode"), s, "mode", "must be \"exact\" or \"paper\", got \"" + mode + "\"");
        }
    }
    double t[3] = {0.0, 0.0, 0.0};
    double deg[3] = {0.0, 0.0, 0.0};
    r.numbers(s, "tool_camera_translation_mm", t, 3, kAny);
    r.numbers(s, "tool_camera_rotation_deg", deg, 3, Range{-360.0, 360.0});
    if (r.failed()) return;
    const PitchYawRoll pyr{deg[0] * std::numbers::pi / 180.0, deg[1] * std::numbers::pi / 180.0,
                           deg[2] * std::numbers::pi / 180.0};
    cfg.T_tool_camera = make_transform(rotation_from_pitch_yaw_roll(pyr), Eigen::Vector3d(t[0], t[1], t[2]));
}

}  // namespace

Result<Config> parse_config(const std::string& toml_text, const std::string& name) {
    toml::table root;
    try {
        root = toml::parse(toml_text, name);
    } catch (const toml::parse_error& e) {
        return make_error(name + ":" + std::to_string(e.source().begin.line) + ":" +
                          std::to_string(e.source().begin.column) + ": " + std::string(e.description()));
    }

    Reader r(name);
    static constexpr std::string_view kSections[] = {
        "camera",     "threshold", "components",   "ccc",       "target",  "target_match", "pose",
        "pose_error", "source",    "scene_source", "pipeline",  "tracker", "display",      "aid",
        "buttons",    "goal",      "service",      "telemetry", "trials"};
    std::array<Section, std::size(kSections)> sections;
    for (std::size_t i = 0; i < sections.size(); ++i) sections[i].name = std::string(kSections[i]);

    for (auto&& [key, node] : root) {
        const int line = key.source().begin.line ? static_cast<int>(key.source().begin.line) : Reader::line_of(node);
        Section* found = nullptr;
        for (auto& s : sections)
            if (key.str() == s.name) found = &s;
        if (!found) {
            r.fail(line, node.is_table() ? "unknown section '[" + std::string(key.str()) + "]'"
                                         : "unknown key '" + std::string(key.str()) + "'");
            continue;
        }
        if (!node.is_table()) {
            r.fail(line, "key '" + found->name + "': expected a table [" + found->name + "], got " +
                             std::string(type_name(node.type())));
            continue;
        }
        found->table = node.as_table();
        found->line = line;
    }

    Config cfg;
    cfg.source_path = name;
    const auto section = [&](std::string_view n) -> const Section& {
        for (const auto& s : sections)
            if (s.name == n) return s;
        assert(false && "section list and readers disagree");
        return sections[0];
    };
    // Each section read on its own: within a reader failed() speaks of its section alone, so one
    // bad key does not hide the next section's problems.
    using Read = void (*)(Reader&, const Section&, Config&);
    const std::pair<std::string_view, Read> readers[] = {
        {"camera", [](Reader& rd, const Section& s, Config& c) { read_camera(rd, s, c.camera); }},
        {"target", [](Reader& rd, const Section& s, Config& c) { read_target(rd, s, c.target); }},
        {"threshold", [](Reader& rd, const Section& s, Config& c) { read_threshold(rd, s, c.detector.threshold); }},
        {"components", [](Reader& rd, const Section& s, Config& c) { read_components(rd, s, c.detector.components); }},
        {"ccc", [](Reader& rd, const Section& s, Config& c) { read_ccc(rd, s, c.detector.ccc); }},
        {"target_match", [](Reader& rd, const Section& s, Config& c) { read_target_match(rd, s, c.detector.target); }},
        {"pose", [](Reader& rd, const Section& s, Config& c) { read_pose(rd, s, c.detector.pose); }},
        {"pose_error", read_pose_error},
        {"source", read_source_section},
        {"scene_source", read_scene_source_section},
        {"pipeline", read_pipeline_section},
        {"tracker", read_tracker_section},
        {"display", read_display_section},
        {"aid", read_aid_section},
        {"buttons", read_buttons_section},
        {"goal", read_goal_section},
        {"service", read_service_section},
        {"telemetry", read_telemetry_section},
        {"trials", read_trials_section},
    };
    for (const auto& [name, read] : readers) {
        r.begin_section();
        read(r, section(name), cfg);
    }
    r.begin_section();
    read_deprecated_retry_keys(r, section("source"), section("service"), cfg);
    if (r.any_failed()) return r.error();
    cfg.warnings = r.take_warnings();
    return cfg;
}

Result<Config> load_config(const std::string& path) {
    // The config is a few KiB; the limit keeps a wrong path (a log, an image) from taking
    // seconds and hundreds of MiB in the TOML parser.
    auto text = read_input_file(path, kMaxConfigBytes, "config");
    if (!text) return text.error();
    return parse_config(*text, path);
}

Config default_config() {
    // Parsed once; the text is compiled in and tested, so failure is a build bug.
    static const Config parsed = [] {
        auto c = parse_config(default_config_text(), "<embedded>");
        assert(c.ok() && "embedded default config does not parse");
        return c.ok() ? std::move(c).value() : Config{};
    }();
    return parsed;
}

}  // namespace teleaid
