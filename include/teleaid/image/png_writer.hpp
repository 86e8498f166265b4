// PNG files for people to look at (snapshots, debug overlays, printable targets): the one PNG
// encoder (libpng). Files are written through the atomic writer (atomic_file.hpp).
#pragma once

#include <string>

#include "teleaid/image/image.hpp"
#include "teleaid/image/rgb_image.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

struct PngOptions {
    // zlib level 0..9; -1 libpng's default. Snapshots are written while the operator waits:
    // speed over the last few percent.
    int compression_level = 3;
    double dpi = 0.0;  // > 0: a pHYs chunk, so the picture prints at its size
};

// 8-bit RGB PNG. Errors name the file.
Result<void> write_png(const std::string& path, const RgbImage& image, const PngOptions& options = {});
// 8-bit greyscale PNG of a luma view (stride honoured).
Result<void> write_png_gray(const std::string& path, ImageView image, const PngOptions& options = {});

}  // namespace teleaid
