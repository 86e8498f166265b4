// Drawing into packed pixels of any PixelFormat: the overlay's primitives. Every primitive
// clips to the canvas's clip rectangle and accepts any coordinates (far outside, huge, NaN);
// nothing is ever written outside it. The canvas remembers the bounding box of what it drew
// (touched()), so the compositor can erase it next time. Coordinates are pixel centres.
#pragma once

#include <cstdint>

#include "teleaid/display/framebuffer.hpp"

namespace teleaid {

struct Rect {
    int x = 0;
    int y = 0;
    int w = 0;
    int h = 0;

    bool empty() const { return w <= 0 || h <= 0; }
    int right() const { return x + w; }   // one past the last column
    int bottom() const { return y + h; }  // one past the last row
    bool contains(int px, int py) const { return px >= x && py >= y && px < right() && py < bottom(); }
    bool operator==(const Rect&) const = default;
};
Rect intersect(const Rect& a, const Rect& b);
Rect bounding_union(const Rect& a, const Rect& b);  // the smallest rect holding both (empty ignored)

struct Point2 {
    double x = 0.0;
    double y = 0.0;
};

class Canvas {
public:
    Canvas() = default;
    explicit Canvas(const PixelView& view) : view_(view), clip_{0, 0, view.width, view.height} {}

    const PixelView& view() const { return view_; }
    // Further drawing is clipped to `r` (inside the view).
    void set_clip(const Rect& r) { clip_ = intersect(r, Rect{0, 0, view_.width, view_.height}); }
    const Rect& clip() const { return clip_; }
    std::uint32_t pack(Rgb c) const { return pack_colour(view_.format, c); }

    // What was drawn since the last reset_touched(), as a bounding box.
    const Rect& touched() const { return touched_; }
    void reset_touched() { touched_ = Rect{}; }

    void put(int x, int y, std::uint32_t pixel);
    void fill_rect(Rect r, std::uint32_t pixel);
    // One-pixel line (Bresenham after clipping to the clip rectangle).
    void line(Point2 a, Point2 b, std::uint32_t pixel);
    // A line `width` px wide with square ends: a filled rotated rectangle.
    void thick_line(Point2 a, Point2 b, double width, std::uint32_t pixel);
    // Fills the convex polygon's pixels whose centres lie inside it (either winding).
    void fill_convex(const Point2* points, int count, std::uint32_t pixel);
    // A 1-bit mask (MSB first, `bytes_per_row` bytes a row, w × h) with its top-left at (x, y):
    // the set bits in `pixel` (glyphs).
    void fill_mask(int x, int y, const std::uint8_t* bits, int bytes_per_row, int w, int h, std::uint32_t pixel);
    // A rectangle's outline, `width` px thick, inside r.
    void frame_rect(Rect r, int width, std::uint32_t pixel);

private:
    void mark(int x0, int y0, int x1, int y1);              // inclusive pixel box, already clipped
    void span(int y, int x0, int x1, std::uint32_t pixel);  // inclusive, already clipped

    PixelView view_;
    Rect clip_;
    Rect touched_;
};

}  // namespace teleaid
