// The TOML config (config/config.hpp), which also carries the camera in TOML ([camera]):
// parse_config on any text gives a config or a "FILE:LINE: key ..." error, never a crash.
#include <cstdint>

#include "fuzz_support.hpp"
#include "teleaid/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto config = teleaid::parse_config(teleaid::fuzz::text_of(data, size), "fuzz.toml");
    if (!config.ok() && config.message().rfind("fuzz.toml", 0) != 0) __builtin_trap();  // errors name the file
    return 0;
}
