// The framebuffer the config asks for: [display] kind = "fbdev" (device) or "file" (file,
// file_width × file_height, file_format). In the devices module, which only app includes, and
// the device library (src/devices/make_framebuffer.cpp) because it can open a device.
#pragma once

#include <memory>

#include "teleaid/display/display_params.hpp"
#include "teleaid/display/framebuffer.hpp"

namespace teleaid {

Result<std::unique_ptr<Framebuffer>> make_framebuffer(const DisplayParams& params);

}  // namespace teleaid
