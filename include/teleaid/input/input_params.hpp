// [buttons]: the operator's panel and what each button does.
#pragma once

#include <string>
#include <vector>

namespace teleaid {

struct ButtonBinding {
    std::string line;        // GPIO line name or offset (as text)
    std::string command;     // command on a short press
    std::string long_command;  // command on a long press ("" for none)
    std::string key;         // keyboard key for the same command ("" for none)
};

struct InputParams {
    enum class Kind { none, gpio, keyboard, script };
    Kind kind = Kind::none;
    std::string chip = "gpiochip0";   // name, label or /dev path
    bool active_low = true;
    bool pull_up = true;
    int debounce_ms = 20;
    int long_press_ms = 800;
    std::string script;               // timed events for Kind::script
    std::vector<ButtonBinding> bindings;
};

}  // namespace teleaid
