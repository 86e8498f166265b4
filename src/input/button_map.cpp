#include "teleaid/input/button_map.hpp"

#include <array>
#include <tuple>
#include <utility>

namespace teleaid {
namespace {

constexpr std::array<std::pair<std::string_view, int>, 9> kNamedKeys = {{
    {"space", ' '},
    {"enter", '\r'},
    {"tab", '\t'},
    {"backspace", 0x7f},
    {"escape", 0x1b},
    {"up", kKeyUp},
    {"down", kKeyDown},
    {"right", kKeyRight},
    {"left", kKeyLeft},
}};

std::string where(const ButtonBinding& b, std::size_t index) {
    return "button " + std::to_string(index + 1) +
           (b.config_line > 0 ? " (config line " + std::to_string(b.config_line) + ")" : std::string());
}

std::string known_commands() {
    std::string list;
    for (int i = 0; i < static_cast<int>(Command::kCount); ++i)
        list += (i ? ", " : "") + std::string(to_string(static_cast<Command>(i)));
    return list;
}

}  // namespace

std::optional<int> key_from_string(std::string_view name) {
    for (const auto& [n, code] : kNamedKeys)
        if (n == name) return code;
    if (name.size() == 1 && name[0] > ' ' && name[0] < 0x7f) return static_cast<unsigned char>(name[0]);
    return std::nullopt;
}

std::string key_to_string(int key) {
    for (const auto& [n, code] : kNamedKeys)
        if (code == key) return std::string(n);
    if (key > ' ' && key < 0x7f) return std::string(1, static_cast<char>(key));
    return "key " + std::to_string(key);
}

Result<ButtonMap> ButtonMap::from_bindings(const std::vector<ButtonBinding>& bindings) {
    ButtonMap map;
    for (std::size_t i = 0; i < bindings.size(); ++i) {
        const ButtonBinding& b = bindings[i];
        ResolvedBinding r;
        r.line = b.line;
        const auto cmd = command_from_string(b.command);
        if (!cmd)
            return make_error(where(b, i) + ": unknown command '" + b.command + "' (known: " + known_commands() + ")");
        r.command = *cmd;
        if (!b.long_command.empty()) {
            const auto lc = command_from_string(b.long_command);
            if (!lc)
                return make_error(where(b, i) + ": unknown long_command '" + b.long_command +
                                  "' (known: " + known_commands() + ")");
            r.long_command = *lc;
        }
        for (const auto& [text, slot, what] :
             {std::tuple{&b.key, &r.key, "key"}, std::tuple{&b.long_key, &r.long_key, "long_key"}}) {
            if (text->empty()) continue;
            const auto k = key_from_string(*text);
            if (!k)
                return make_error(where(b, i) + ": unknown " + what + " '" + *text +
                                  "' (one printable character, or space, enter, tab, backspace, escape, up, down, "
                                  "left, right)");
            *slot = *k;
        }
        if (r.long_key && !r.long_command)
            return make_error(where(b, i) + ": long_key '" + b.long_key + "' given without a long_command");
        if (r.line.empty() && !r.key && !r.long_key) return make_error(where(b, i) + ": needs a line or a key");
        for (std::size_t j = 0; j < map.bindings_.size(); ++j) {
            const ResolvedBinding& o = map.bindings_[j];
            if (!r.line.empty() && o.line == r.line)
                return make_error(where(b, i) + ": line '" + r.line + "' is already bound by " + where(bindings[j], j));
            for (const auto k : {r.key, r.long_key})
                if (k && (o.key == k || o.long_key == k))
                    return make_error(where(b, i) + ": key '" + key_to_string(*k) + "' is already bound by " +
                                      where(bindings[j], j));
        }
        if (r.key && r.key == r.long_key) return make_error(where(b, i) + ": key and long_key are the same");
        map.bindings_.push_back(std::move(r));
    }
    return map;
}

std::vector<bool> ButtonMap::waits_for_long() const {
    std::vector<bool> w;
    w.reserve(bindings_.size());
    for (const auto& b : bindings_) w.push_back(b.long_command.has_value());
    return w;
}

Command ButtonMap::command_for(const Press& press) const {
    const ResolvedBinding& b = bindings_.at(static_cast<std::size_t>(press.line));
    return press.kind == PressKind::kLong && b.long_command ? *b.long_command : b.command;
}

std::optional<Command> ButtonMap::command_for_key(int key) const {
    for (const auto& b : bindings_) {
        if (b.key == key) return b.command;
        if (b.long_key == key) return b.long_command;
    }
    return std::nullopt;
}

std::optional<int> ButtonMap::index_of_line(std::string_view line) const {
    for (std::size_t i = 0; i < bindings_.size(); ++i)
        if (!bindings_[i].line.empty() && bindings_[i].line == line) return static_cast<int>(i);
    return std::nullopt;
}

}  // namespace teleaid
