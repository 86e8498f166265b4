// The one place a Source is chosen: from [source] kind (and [camera] for the size).
//   synthetic → SyntheticSource (trajectory, fps, buffers, paced, live, frames; prerender > 0
//               renders that many frames here, before returning)
//   v4l2      → V4l2Source on source.device, inside a ReopeningSource (reopen_*_ms, stall_ms)
//   y4m       → Y4mSource on source.path;  pgm_dir → PgmDirectorySource on source.path
// File sources refuse (in start()) frames of another size than [camera] width × height.
// Nothing is opened here; call start() on the result. In the devices module (docs/DESIGN.md
// "Layering"), which only app includes, and the device library: link teleaid_devices.
#pragma once

#include <memory>

#include "teleaid/capture/source.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

Result<std::unique_ptr<Source>> make_source(const Config& config);

// The scene camera of [scene_source] (enabled): the same kinds at its own width × height, in
// colour (V4L2 "auto" prefers NV12/YUYV; a Y4M keeps its 4:2:0 chroma; synthetic →
// SyntheticSceneSource on [source]'s clock). Nothing is opened here.
Result<std::unique_ptr<Source>> make_scene_source(const Config& config);

}  // namespace teleaid
