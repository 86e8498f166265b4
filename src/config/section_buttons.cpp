#include "sections.hpp"

#include "teleaid/input/button_map.hpp"
#include "teleaid/input/command.hpp"

namespace teleaid::config_detail {
namespace {

// One [[buttons.button]] table: line, command, long_command, key, long_key.
void read_binding(Reader& r, const Section& s, ButtonBinding& b) {
    r.only_keys(s, {"line", "command", "long_command", "key", "long_key"});
    if (const toml::node* n = s.get("line"); n && !r.failed()) {
        if (const auto* i = n->as_integer()) {
            if (i->get() < 0 || i->get() > 65535)
                r.fail_key(Reader::line_of(*n), s, "line",
                           "an offset must be in 0..65535, got " + std::to_string(i->get()));
            b.line = std::to_string(i->get());
        } else if (const auto* str = n->as_string()) {
            b.line = str->get();
            if (b.line.empty())
                r.fail_key(Reader::line_of(*n), s, "line", "must not be empty (leave it out for a key only)");
        } else {
            r.fail_key(Reader::line_of(*n), s, "line",
                       "expected a line offset (integer) or name (string), got " + std::string(type_name(n->type())));
        }
    }
    if (!s.get("command") && !r.failed()) r.fail(s.line, "key '" + s.name + ".command': missing (what a press does)");
    r.string(s, "command", b.command);
    r.string(s, "long_command", b.long_command);
    r.string(s, "key", b.key);
    r.string(s, "long_key", b.long_key);
    if (r.failed()) return;
    for (const auto& [key, value] : {std::pair{"command", &b.command}, std::pair{"long_command", &b.long_command}}) {
        if (s.get(key) && !command_from_string(*value)) {
            std::string known;
            for (int c = 0; c < static_cast<int>(Command::kCount); ++c)
                known += (c ? ", " : "") + std::string(to_string(static_cast<Command>(c)));
            r.fail_key(r.line_of(s, key), s, key, "unknown command \"" + *value + "\" (known: " + known + ")");
            return;
        }
    }
    for (const auto& [key, value] : {std::pair{"key", &b.key}, std::pair{"long_key", &b.long_key}}) {
        if (s.get(key) && !key_from_string(*value)) {
            r.fail_key(
                r.line_of(s, key), s, key,
                "unknown key \"" + *value +
                    "\" (one printable character, or space, enter, tab, backspace, escape, up, down, left, right)");
            return;
        }
    }
}

}  // namespace

void read_buttons_section(Reader& r, const Section& s, Config& cfg) {
    InputParams& p = cfg.input;
    r.only_keys(s, {"kind", "chip", "active_low", "pull_up", "debounce_ms", "long_press_ms", "script",
                    "script_realtime", "keyboard_device", "threshold_offset_step", "min_contrast_step", "button"});
    int kind = static_cast<int>(p.kind);
    r.choice(s, "kind", kind, {"none", "gpio", "keyboard", "script"});
    p.kind = static_cast<InputParams::Kind>(kind);
    r.string(s, "chip", p.chip);
    r.boolean(s, "active_low", p.active_low);
    r.boolean(s, "pull_up", p.pull_up);
    r.integer(s, "debounce_ms", p.debounce_ms, 0, 1000);
    r.integer(s, "long_press_ms", p.long_press_ms, 50, 10000);
    r.string(s, "script", p.script);
    r.boolean(s, "script_realtime", p.script_realtime);
    r.string(s, "keyboard_device", p.keyboard_device);
    r.integer(s, "threshold_offset_step", p.threshold_offset_step, 1, 64);
    r.integer(s, "min_contrast_step", p.min_contrast_step, 1, 64);
    if (r.failed()) return;
    if (p.long_press_ms <= p.debounce_ms)
        r.fail_key(r.line_of(s, s.get("long_press_ms") ? "long_press_ms" : "debounce_ms"), s, "long_press_ms",
                   "must be longer than debounce_ms (" + std::to_string(p.debounce_ms) + "), got " +
                       std::to_string(p.long_press_ms));

    if (const toml::node* n = s.get("button"); n && !r.failed()) {
        const auto* arr = n->as_array();
        if (!arr || !arr->is_array_of_tables()) {
            r.fail_key(Reader::line_of(*n), s, "button",
                       "expected [[buttons.button]] tables, got " + std::string(type_name(n->type())));
            return;
        }
        std::vector<ButtonBinding> bindings;
        for (std::size_t i = 0; i < arr->size() && !r.failed(); ++i) {
            const toml::node& e = (*arr)[i];
            Section b{"buttons.button", e.as_table(), Reader::line_of(e)};
            ButtonBinding binding;
            binding.config_line = b.line;
            read_binding(r, b, binding);
            bindings.push_back(std::move(binding));
        }
        if (r.failed()) return;
        // Duplicate lines or keys, a line-less binding without a key, a long_key without a long_command.
        if (auto map = ButtonMap::from_bindings(bindings); !map) {
            r.fail(Reader::line_of(*n), "key 'buttons.button': " + map.message());
            return;
        }
        p.bindings = std::move(bindings);
    }
    if (r.failed()) return;
    if (p.kind == InputParams::Kind::script && p.script.empty())
        r.fail_key(r.line_of(s, "kind"), s, "script", "kind = \"script\" needs a script file");
}

void read_goal_section(Reader& r, const Section& s, Config& cfg) {
    GoalParams& p = cfg.goal;
    r.only_keys(s, {"file", "directory", "state_file"});
    r.string(s, "file", p.file);
    r.string(s, "directory", p.directory);
    r.string(s, "state_file", p.state_file);
}

}  // namespace teleaid::config_detail
