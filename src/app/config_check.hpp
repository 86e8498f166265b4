// What can be checked of a config without opening a device: `check-config` prints it, `run`
// refuses to start on it, and a reload (SIGHUP) that it refuses keeps the running session.
#pragma once

#include <string>
#include <vector>

#include "teleaid/config/config.hpp"

namespace teleaid::app {

// Whether the session can be built: [source] (a file source's path exists and is a Y4M file of
// the camera's size, or a directory; a device path names no other kind of file) and [display]
// (the framebuffer file is a regular file of ours or can be created; the device path names no
// other kind of file). One message per problem, naming the file or key.
std::vector<std::string> check_startable(const Config& config);

// [scene_source], where present: the same checks as [source] (its own size; a recording 4:2:0 or
// mono), and a layout that shows it. check-config lists them; `run` only warns (the scene camera
// is optional: its absence never stops the wrist view or the aid).
std::vector<std::string> check_scene_source(const Config& config);

// The files the config names that the service reads: the button script, the goal file, the
// goal directory and the state file (parsed and matched against the camera and target).
std::vector<std::string> check_named_files(const Config& config);

}  // namespace teleaid::app
