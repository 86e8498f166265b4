// Button scripts (input/scripted_input.hpp): any text gives a script or "FILE:LINE: ..." and a
// parsed script plays to its end (times as the script says) without overflow.
#include <cstdint>
#include <vector>

#include "fuzz_support.hpp"
#include "teleaid/input/button_map.hpp"
#include "teleaid/input/scripted_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // The panel of tests/test_input.cpp: two GPIO lines with long presses, and a key.
    static const teleaid::ButtonMap map =
        teleaid::ButtonMap::from_bindings({{"5", "toggle_crosshairs", "toggle_wireframe", "c", "w", 0},
                                           {"BTN_GOAL", "set_goal_to_current", "save_goal", "g", "s", 0},
                                           {"", "snapshot", "", "space", "", 0}})
            .value();
    teleaid::ScriptedInput::Options options;
    options.realtime = false;
    options.start_ns = 0;
    auto script = teleaid::ScriptedInput::from_text(teleaid::fuzz::text_of(data, size), "script.txt", map,
                                                    teleaid::DebounceParams{20, 800}, options);
    if (!script.ok()) return 0;
    if (!(*script)->start().ok()) return 0;
    std::vector<teleaid::CommandEvent> out;
    for (int i = 0; i < 100000; ++i) {
        const auto w = (*script)->wait(0, out);
        if (!w.ok() || *w == teleaid::WaitStatus::kEnd) break;
    }
    return 0;
}
