// An owning, tightly packed 8-bit RGB image: pictures made for people (debug overlays, PNG
// snapshots), not the luma the vision stages read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "teleaid/image/image.hpp"

namespace teleaid {

struct RgbImage {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> rgb;  // row-major, 3 bytes (R, G, B) per pixel, no padding

    RgbImage() = default;
    RgbImage(int w, int h, std::uint8_t fill = 0)
        : width(w), height(h), rgb(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3, fill) {}

    bool empty() const { return width <= 0 || height <= 0; }
    bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
    // The pixel's 3 bytes; the caller keeps (x, y) inside the image.
    std::uint8_t* at(int x, int y) { return rgb.data() + offset(x, y); }
    const std::uint8_t* at(int x, int y) const { return rgb.data() + offset(x, y); }
    std::uint8_t* row(int y) { return at(0, y); }
    const std::uint8_t* row(int y) const { return at(0, y); }

    // Grey copied into all three channels (honours the view's stride).
    static RgbImage from_gray(ImageView gray) {
        if (gray.empty()) return RgbImage();
        RgbImage out(gray.width, gray.height);
        for (int y = 0; y < gray.height; ++y) {
            const std::uint8_t* src = gray.row(y);
            std::uint8_t* dst = out.row(y);
            for (int x = 0; x < gray.width; ++x, dst += 3) dst[0] = dst[1] = dst[2] = src[x];
        }
        return out;
    }

private:
    std::size_t offset(int x, int y) const {
        return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3;
    }
};

}  // namespace teleaid
