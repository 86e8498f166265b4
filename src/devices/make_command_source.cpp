// In the device library because it builds GpioButtons.
#include "teleaid/devices/make_command_source.hpp"

#include "teleaid/input/gpio_buttons.hpp"
#include "teleaid/input/keyboard_input.hpp"
#include "teleaid/input/scripted_input.hpp"

namespace teleaid {

Result<std::unique_ptr<CommandSource>> make_command_source(const InputParams& params) {
    auto map = ButtonMap::from_bindings(params.bindings);
    if (!map) return map.error();
    const DebounceParams debounce{params.debounce_ms, params.long_press_ms};
    switch (params.kind) {
        case InputParams::Kind::none: return std::unique_ptr<CommandSource>();
        case InputParams::Kind::gpio: {
            GpioOptions o;
            o.chip = params.chip;
            o.active_low = params.active_low;
            o.pull_up = params.pull_up;
            o.debounce = debounce;
            return std::unique_ptr<CommandSource>(new GpioButtons(std::move(o), std::move(map).value()));
        }
        case InputParams::Kind::keyboard:
            return std::unique_ptr<CommandSource>(new KeyboardInput(params.keyboard_device, std::move(map).value()));
        case InputParams::Kind::script: {
            ScriptedInput::Options o;
            o.realtime = params.script_realtime;
            auto s = ScriptedInput::from_file(params.script, std::move(map).value(), debounce, o);
            if (!s) return s.error();
            return std::unique_ptr<CommandSource>(std::move(s).value());
        }
    }
    return make_error("unknown [buttons] kind");
}

}  // namespace teleaid
