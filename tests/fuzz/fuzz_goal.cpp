// Goal and state files (goal/goal_file.hpp, pipeline/state_file.hpp): any text gives a goal (or
// state) or an error naming the file, never a crash; a parsed goal writes back to the same goal.
#include <cstdint>

#include "fuzz_support.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/goal/goal_file.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/pipeline/state_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text = teleaid::fuzz::text_of(data, size);
    static const teleaid::Config config = teleaid::default_config();
    if (auto goal = teleaid::parse_goal(text, "goal.toml"); goal.ok()) {
        auto again = teleaid::parse_goal(teleaid::goal_to_toml(*goal), "again.toml");
        if (!again.ok() || again->name != goal->name) __builtin_trap();
    }
    (void)teleaid::parse_goal_for(text, "goal.toml", config.camera, config.target);
    teleaid::OperatorState state = teleaid::initial_operator_state(config);
    (void)teleaid::parse_state(text, "state.toml", state);
    return 0;
}
