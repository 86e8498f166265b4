#include "teleaid/pipeline/state_file.hpp"

#include <unistd.h>

#include <cerrno>

#include <toml++/toml.h>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid {
namespace {

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

}  // namespace

std::string state_to_toml(const OperatorState& s) {
    const auto b = [](bool v) { return v ? "true" : "false"; };
    std::string t;
    t += "# teleaid operator settings, written by the panel (the config's values are the defaults).\n";
    t += "[aid]\n";
    t += std::string("crosshairs = ") + b(s.aid.crosshairs) + "\n";
    t += std::string("wireframe = ") + b(s.aid.wireframe) + "\n";
    t += std::string("orientation_reticle = ") + b(s.aid.orientation_reticle) + "\n";
    t += std::string("orientation_text = ") + b(s.aid.orientation_text) + "\n";
    t += std::string("translation_reticle = ") + b(s.aid.translation_reticle) + "\n";
    t += std::string("translation_text = ") + b(s.aid.translation_text) + "\n";
    t += "\n[threshold]\n";
    t += "threshold_offset = " + std::to_string(s.threshold_offset) + "\n";
    t += "min_contrast = " + std::to_string(s.min_contrast) + "\n";
    t += "\n[tracker]\n";
    t += std::string("tracking = ") + b(s.tracking) + "\n";
    return t;
}

Result<void> parse_state(const std::string& text, const std::string& file, OperatorState& state) {
    toml::table root;
    try {
        root = toml::parse(text, file);
    } catch (const toml::parse_error& e) {
        return make_error(file + ":" + std::to_string(e.source().begin.line) +
                          ": not a valid state file: " + std::string(e.description()));
    }
    OperatorState s = state;
    // Every key the file may hold: section, key, and where it goes (a flag or a bounded integer).
    struct Key {
        const char* section;
        const char* key;
        bool* flag;
        int* integer;
        int lo, hi;
    };
    const Key keys[] = {
        {"aid", "crosshairs", &s.aid.crosshairs, nullptr, 0, 0},
        {"aid", "wireframe", &s.aid.wireframe, nullptr, 0, 0},
        {"aid", "orientation_reticle", &s.aid.orientation_reticle, nullptr, 0, 0},
        {"aid", "orientation_text", &s.aid.orientation_text, nullptr, 0, 0},
        {"aid", "translation_reticle", &s.aid.translation_reticle, nullptr, 0, 0},
        {"aid", "translation_text", &s.aid.translation_text, nullptr, 0, 0},
        {"threshold", "threshold_offset", nullptr, &s.threshold_offset, -128, 127},
        {"threshold", "min_contrast", nullptr, &s.min_contrast, 1, 255},
        {"tracker", "tracking", &s.tracking, nullptr, 0, 0},
    };
    const auto err = [&](const toml::node& n, const std::string& key, const std::string& what) {
        return make_error(file + ":" + std::to_string(line_of(n)) + ": key '" + key + "': " + what);
    };
    for (auto&& [section, node] : root) {
        const std::string name(section.str());
        const toml::table* t = node.as_table();
        if (!t || (name != "aid" && name != "threshold" && name != "tracker"))
            return err(node, name, "unknown section in a state file (known: [aid], [threshold], [tracker])");
        for (auto&& [k, v] : *t) {
            const std::string full = name + "." + std::string(k.str());
            const Key* key = nullptr;
            for (const Key& candidate : keys)
                if (name == candidate.section && k.str() == candidate.key) key = &candidate;
            if (!key) return err(v, full, "unknown key in a state file");
            if (key->flag) {
                const auto* b = v.as_boolean();
                if (!b) return err(v, full, "expected true or false");
                *key->flag = b->get();
            } else {
                const auto* i = v.as_integer();
                if (!i || i->get() < key->lo || i->get() > key->hi)
                    return err(v, full,
                               "expected an integer in " + std::to_string(key->lo) + ".." + std::to_string(key->hi));
                *key->integer = static_cast<int>(i->get());
            }
        }
    }
    state = s;
    return {};
}

Result<void> save_state_file(const std::string& file, const OperatorState& state) {
    if (file.empty()) return {};
    return write_file_atomically(file, state_to_toml(state));
}

Result<void> load_state_file(const std::string& file, OperatorState& state) {
    if (file.empty()) return {};
    if (::access(file.c_str(), F_OK) != 0 && errno == ENOENT) return {};
    auto text = read_whole_file(file);
    if (!text) return text.error();
    return parse_state(text.value(), file, state);
}

}  // namespace teleaid
