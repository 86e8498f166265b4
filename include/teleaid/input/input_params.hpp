// [buttons]: the operator's panel and what each button does.
#pragma once

#include <string>
#include <vector>

namespace teleaid {

// One [[buttons.button]] of the config: a physical button and/or a key and its commands.
struct ButtonBinding {
    std::string line;          // GPIO line name, or offset as decimal text ("" for a key only)
    std::string command;       // command on a short press (see command.hpp for the names)
    std::string long_command;  // command on a long press ("" for none: the press fires at once)
    std::string key;           // keyboard key for `command` ("" for none; see button_map.hpp)
    std::string long_key;      // keyboard key for `long_command` ("" for none)
    int config_line = 0;       // where it was written in the config (for messages)
};

struct InputParams {
    enum class Kind { none, gpio, keyboard, script };
    Kind kind = Kind::none;
    std::string chip = "gpiochip0";  // name, label, number or /dev path
    bool active_low = true;          // buttons pull the line to ground when pressed
    bool pull_up = true;             // ask the kernel for the internal pull-up where it has one
    int debounce_ms = 20;
    int long_press_ms = 800;
    std::string script;             // timed events for Kind::script (see scripted_input.hpp)
    bool script_realtime = true;    // wait for each event's time (false: as fast as read)
    std::string keyboard_device;    // tty for Kind::keyboard ("" for the standard input)
    int threshold_offset_step = 2;  // grey levels per contrast_up/contrast_down
    int min_contrast_step = 4;      // grey levels per min_contrast_up/min_contrast_down
    std::vector<ButtonBinding> bindings;
};

}  // namespace teleaid
