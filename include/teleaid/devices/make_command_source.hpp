// The command source a config asks for ([buttons] kind): GPIO buttons, the keyboard or a script.
// In the devices module: only the app calls this (it picks devices); the source is not started yet.
#pragma once

#include <memory>

#include "teleaid/input/command_source.hpp"
#include "teleaid/input/input_params.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// nullptr for kind "none". Errors: an invalid button map, an unreadable or invalid script.
Result<std::unique_ptr<CommandSource>> make_command_source(const InputParams& params);

}  // namespace teleaid
