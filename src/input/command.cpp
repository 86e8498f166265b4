#include "teleaid/input/command.hpp"

#include <array>

namespace teleaid {
namespace {

constexpr std::array<std::string_view, static_cast<std::size_t>(Command::kCount)> kNames = {
    "toggle_crosshairs",
    "toggle_wireframe",
    "toggle_orientation_reticle",
    "toggle_orientation_text",
    "toggle_translation_reticle",
    "toggle_translation_text",
    "toggle_tracking",
    "set_goal_to_current",
    "save_goal",
    "load_goal",
    "set_goal_to_object",
    "next_goal",
    "clear_goal",
    "contrast_up",
    "contrast_down",
    "min_contrast_up",
    "min_contrast_down",
    "snapshot",
    "trial_start",
    "trial_done",
};

}  // namespace

std::string_view to_string(Command c) {
    const auto i = static_cast<std::size_t>(c);
    return i < kNames.size() ? kNames[i] : "unknown";
}

std::optional<Command> command_from_string(std::string_view name) {
    for (std::size_t i = 0; i < kNames.size(); ++i)
        if (kNames[i] == name) return static_cast<Command>(i);
    return std::nullopt;
}

}  // namespace teleaid
