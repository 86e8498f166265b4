// The config's button bindings resolved to commands: binding i is debouncer line i; each has a
// short-press command, an optional long-press command, and optional keyboard keys.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "teleaid/input/command.hpp"
#include "teleaid/input/debounce.hpp"
#include "teleaid/input/input_params.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// Keyboard keys are one printable character ("c", "+", "G": case matters) or one of the names
// "space", "enter", "tab", "backspace", "escape", "up", "down", "left", "right". Key codes are
// the character itself, or the values below for the named keys that are not one byte.
inline constexpr int kKeyUp = 0x101;
inline constexpr int kKeyDown = 0x102;
inline constexpr int kKeyRight = 0x103;
inline constexpr int kKeyLeft = 0x104;
std::optional<int> key_from_string(std::string_view name);
std::string key_to_string(int key);

struct ResolvedBinding {
    std::string line;  // as in the config ("" for a key-only binding)
    Command command = Command::kCount;
    std::optional<Command> long_command;
    std::optional<int> key;
    std::optional<int> long_key;
};

class ButtonMap {
public:
    ButtonMap() = default;
    // Refuses unknown command or key names, and a line or key bound twice (message names
    // the binding's config line).
    static Result<ButtonMap> from_bindings(const std::vector<ButtonBinding>& bindings);

    const std::vector<ResolvedBinding>& bindings() const { return bindings_; }
    int size() const { return static_cast<int>(bindings_.size()); }

    // Per binding: does it wait to tell a long press from a short one (Debouncer's argument)?
    std::vector<bool> waits_for_long() const;
    // The command a press of binding `index` means (a long press without a long command means
    // the short one).
    Command command_for(const Press& press) const;
    // The command a key stands for, if any.
    std::optional<Command> command_for_key(int key) const;
    // The binding index of a line ("5" or "BTN_GOAL"), if bound.
    std::optional<int> index_of_line(std::string_view line) const;

private:
    std::vector<ResolvedBinding> bindings_;
};

}  // namespace teleaid
