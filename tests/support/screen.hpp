// A 32 bpp screen in memory for the display tests: a PixelView over owned pixels.
#pragma once

#include <cstdint>
#include <vector>

#include "teleaid/display/framebuffer.hpp"

namespace teleaid::test {

struct Screen {
    std::vector<std::uint32_t> pixels;
    PixelView view;
    Screen(int w, int h) : pixels(static_cast<std::size_t>(w) * h) {
        view.data = reinterpret_cast<std::uint8_t*>(pixels.data());
        view.width = w;
        view.height = h;
        view.line_length = w * 4;
    }
    std::uint32_t at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * view.width + x]; }
};

}  // namespace teleaid::test
