#include "sections.hpp"

namespace teleaid::config_detail {

void read_tracker_section(Reader& r, const Section& s, Config& cfg) {
    TrackerParams& p = cfg.tracker;
    r.only_keys(s, {"window_scale", "min_window_px", "max_window_px", "alpha", "beta", "gamma", "rays",
                    "profile_tracking", "symmetry_path", "max_trusted_streak_px"});
    r.number(s, "window_scale", p.window_scale, Range{1.0, 20.0});
    r.number(s, "min_window_px", p.min_window_px, Range{4.0, 1000.0});
    r.number(s, "max_window_px", p.max_window_px, Range{4.0, 4000.0});
    r.number(s, "alpha", p.alpha, Range{0.0, 1.0, true});
    r.number(s, "beta", p.beta, Range{0.0, 2.0});
    r.number(s, "gamma", p.gamma, Range{0.0, 1.0});
    r.integer(s, "rays", p.rays, CccParams::kMinRays, CccParams::kMaxProfileRays);  // each refinement keeps its profile
    r.boolean(s, "profile_tracking", p.profile_tracking);
    r.boolean(s, "symmetry_path", p.symmetry_path);
    r.number(s, "max_trusted_streak_px", p.max_trusted_streak_px, Range{1.0, 200.0});
    if (!r.failed() && p.max_window_px < p.min_window_px)
        r.fail_key(r.line_of(s, "max_window_px"), s, "max_window_px", "must be >= min_window_px");
}

}  // namespace teleaid::config_detail
