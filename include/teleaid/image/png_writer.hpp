// PNG files for people to look at (snapshots, debug overlays), written with libpng.
// Both writers are atomic: a temporary file beside PATH, flushed to disk, then renamed.
#pragma once

#include <string>

#include "teleaid/image/image.hpp"
#include "teleaid/image/rgb_image.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// 8-bit RGB PNG. Errors name the file.
Result<void> write_png(const std::string& path, const RgbImage& image);
// 8-bit greyscale PNG of a luma view (stride honoured).
Result<void> write_png_gray(const std::string& path, ImageView image);

}  // namespace teleaid
