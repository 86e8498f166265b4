// Debug drawing on an RgbImage: lines, crosses, circles and a built-in 5×7 bitmap font.
// Every function clips to the image and accepts any coordinates (far outside, huge, NaN).
#pragma once

#include <cstdint>
#include <string_view>

#include "teleaid/image/rgb_image.hpp"

namespace teleaid {

struct Rgb {
    std::uint8_t r = 0;
    std::uint8_t g = 0;
    std::uint8_t b = 0;
};

// Glyph cell of draw_text at scale 1: 5×7 glyph plus one column and one row of spacing.
inline constexpr int kFontAdvance = 6;
inline constexpr int kFontLineHeight = 8;

// Sets one pixel if it is inside the image.
void put_pixel(RgbImage& image, int x, int y, Rgb colour);
// A line between pixel-centre coordinates (sub-pixel endpoints are rounded along the line);
// thickness > 1 draws a square pen of that width centred on the line.
void draw_line(RgbImage& image, double x0, double y0, double x1, double y1, Rgb colour, int thickness = 1);
// A '+' of arms half_size pixels long centred on (x, y).
void draw_cross(RgbImage& image, double x, double y, int half_size, Rgb colour);
// A one-pixel circle outline: the pixels whose centres lie within 0.5 px of the circle.
void draw_circle(RgbImage& image, double cx, double cy, double radius, Rgb colour);
// Text with its top-left corner at (x, y); '\n' starts a new line; characters outside
// printable ASCII draw as '?'. scale multiplies each font pixel (1..64).
void draw_text(RgbImage& image, int x, int y, std::string_view text, Rgb colour, int scale = 1);
// Width in pixels of the longest line of `text` as draw_text draws it (without trailing spacing).
int text_width(std::string_view text, int scale = 1);

}  // namespace teleaid
