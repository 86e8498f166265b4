#include "sections.hpp"

namespace teleaid::config_detail {

void read_buttons_section(Reader& r, const Section& s, Config& cfg) {
    InputParams& p = cfg.input;
    r.only_keys(s, {"kind", "chip", "active_low", "pull_up", "debounce_ms", "long_press_ms", "script"});
    int kind = static_cast<int>(p.kind);
    r.choice(s, "kind", kind, {"none", "gpio", "keyboard", "script"});
    p.kind = static_cast<InputParams::Kind>(kind);
    r.string(s, "chip", p.chip);
    r.boolean(s, "active_low", p.active_low);
    r.boolean(s, "pull_up", p.pull_up);
    r.integer(s, "debounce_ms", p.debounce_ms, 0, 1000);
    r.integer(s, "long_press_ms", p.long_press_ms, 50, 10000);
    r.string(s, "script", p.script);
}

void read_goal_section(Reader& r, const Section& s, Config& cfg) {
    GoalParams& p = cfg.goal;
    r.only_keys(s, {"file", "directory", "state_file"});
    r.string(s, "file", p.file);
    r.string(s, "directory", p.directory);
    r.string(s, "state_file", p.state_file);
}

}  // namespace teleaid::config_detail
