#include "teleaid/image/draw.hpp"

#include <algorithm>
#include <cmath>

namespace teleaid {
namespace {

// 5×7 glyphs for ASCII 32..126, one byte per row from the top, bit 4 = leftmost column.
constexpr std::uint8_t kFont[95][7] = {
    {0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000},  // ' '
    {0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00000, 0b00100},  // !
    {0b01010, 0b01010, 0b01010, 0b00000, 0b00000, 0b00000, 0b00000},  // "
    {0b01010, 0b01010, 0b11111, 0b01010, 0b11111, 0b01010, 0b01010},  // #
    {0b00100, 0b01111, 0b10100, 0b01110, 0b00101, 0b11110, 0b00100},  // $
    {0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011},  // %
    {0b01100, 0b10010, 0b10100, 0b01000, 0b10101, 0b10010, 0b01101},  // &
    {0b01100, 0b00100, 0b01000, 0b00000, 0b00000, 0b00000, 0b00000},  // '
    {0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010},  // (
    {0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000},  // )
    {0b00000, 0b00100, 0b10101, 0b01110, 0b10101, 0b00100, 0b00000},  // *
    {0b00000, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0b00000},  // +
    {0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b00100, 0b01000},  // ,
    {0b00000, 0b00000, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000},  // -
    {0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b01100},  // .
    {0b00000, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b00000},  // /
    {0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110},  // 0
    {0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110},  // 1
    {0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111},  // 2
    {0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110},  // 3
    {0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010},  // 4
    {0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110},  // 5
    {0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110},  // 6
    {0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000},  // 7
    {0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110},  // 8
    {0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100},  // 9
    {0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b01100, 0b00000},  // :
    {0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b00100, 0b01000},  // ;
    {0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010},  // <
    {0b00000, 0b00000, 0b11111, 0b00000, 0b11111, 0b00000, 0b00000},  // =
    {0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000},  // >
    {0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b00000, 0b00100},  // ?
    {0b01110, 0b10001, 0b00001, 0b01101, 0b10101, 0b10101, 0b01110},  // @
    {0b01110, 0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001},  // A
    {0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110},  // B
    {0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110},  // C
    {0b11100, 0b10010, 0b10001, 0b10001, 0b10001, 0b10010, 0b11100},  // D
    {0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111},  // E
    {0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000},  // F
    {0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111},  // G
    {0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001},  // H
    {0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110},  // I
    {0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100},  // J
    {0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001},  // K
    {0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111},  // L
    {0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001},  // M
    {0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001},  // N
    {0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110},  // O
    {0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000},  // P
    {0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101},  // Q
    {0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001},  // R
    {0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110},  // S
    {0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100},  // T
    {0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110},  // U
    {0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100},  // V
    {0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010},  // W
    {0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001},  // X
    {0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100},  // Y
    {0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111},  // Z
    {0b01110, 0b01000, 0b01000, 0b01000, 0b01000, 0b01000, 0b01110},  // [
    {0b00000, 0b10000, 0b01000, 0b00100, 0b00010, 0b00001, 0b00000},  // backslash
    {0b01110, 0b00010, 0b00010, 0b00010, 0b00010, 0b00010, 0b01110},  // ]
    {0b00100, 0b01010, 0b10001, 0b00000, 0b00000, 0b00000, 0b00000},  // ^
    {0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b11111},  // _
    {0b01000, 0b00100, 0b00010, 0b00000, 0b00000, 0b00000, 0b00000},  // `
    {0b00000, 0b00000, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111},  // a
    {0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b11110},  // b
    {0b00000, 0b00000, 0b01110, 0b10000, 0b10000, 0b10001, 0b01110},  // c
    {0b00001, 0b00001, 0b01101, 0b10011, 0b10001, 0b10001, 0b01111},  // d
    {0b00000, 0b00000, 0b01110, 0b10001, 0b11111, 0b10000, 0b01110},  // e
    {0b00110, 0b01001, 0b01000, 0b11100, 0b01000, 0b01000, 0b01000},  // f
    {0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110},  // g
    {0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001},  // h
    {0b00100, 0b00000, 0b01100, 0b00100, 0b00100, 0b00100, 0b01110},  // i
    {0b00010, 0b00000, 0b00110, 0b00010, 0b00010, 0b10010, 0b01100},  // j
    {0b10000, 0b10000, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010},  // k
    {0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110},  // l
    {0b00000, 0b00000, 0b11010, 0b10101, 0b10101, 0b10001, 0b10001},  // m
    {0b00000, 0b00000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001},  // n
    {0b00000, 0b00000, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110},  // o
    {0b00000, 0b00000, 0b11110, 0b10001, 0b11110, 0b10000, 0b10000},  // p
    {0b00000, 0b00000, 0b01101, 0b10011, 0b01111, 0b00001, 0b00001},  // q
    {0b00000, 0b00000, 0b10110, 0b11001, 0b10000, 0b10000, 0b10000},  // r
    {0b00000, 0b00000, 0b01110, 0b10000, 0b01110, 0b00001, 0b11110},  // s
    {0b01000, 0b01000, 0b11100, 0b01000, 0b01000, 0b01001, 0b00110},  // t
    {0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b10011, 0b01101},  // u
    {0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100},  // v
    {0b00000, 0b00000, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010},  // w
    {0b00000, 0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001},  // x
    {0b00000, 0b00000, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110},  // y
    {0b00000, 0b00000, 0b11111, 0b00010, 0b00100, 0b01000, 0b11111},  // z
    {0b00010, 0b00100, 0b00100, 0b01000, 0b00100, 0b00100, 0b00010},  // {
    {0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100},  // |
    {0b01000, 0b00100, 0b00100, 0b00010, 0b00100, 0b00100, 0b01000},  // }
    {0b00000, 0b00000, 0b01000, 0b10101, 0b00010, 0b00000, 0b00000},  // ~
};

void set(RgbImage& image, int x, int y, Rgb c) {
    std::uint8_t* p = image.at(x, y);
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
}

// Fills [x0, x1) × [y0, y1), clipped. 64-bit coordinates so callers need not clamp first.
void fill_rect(RgbImage& image, long long x0, long long y0, long long x1, long long y1, Rgb c) {
    x0 = std::max(x0, 0LL);
    y0 = std::max(y0, 0LL);
    x1 = std::min(x1, static_cast<long long>(image.width));
    y1 = std::min(y1, static_cast<long long>(image.height));
    for (long long y = y0; y < y1; ++y)
        for (long long x = x0; x < x1; ++x) set(image, static_cast<int>(x), static_cast<int>(y), c);
}

// Liang–Barsky: clips the segment to [lo_x, hi_x] × [lo_y, hi_y]; false if nothing is left.
bool clip_segment(double& x0, double& y0, double& x1, double& y1, double lo_x, double lo_y, double hi_x, double hi_y) {
    const double dx = x1 - x0, dy = y1 - y0;
    double t0 = 0.0, t1 = 1.0;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {x0 - lo_x, hi_x - x0, y0 - lo_y, hi_y - y0};
    for (int i = 0; i < 4; ++i) {
        if (p[i] == 0.0) {
            if (q[i] < 0.0) return false;
            continue;
        }
        const double r = q[i] / p[i];
        if (p[i] < 0.0) {
            if (r > t1) return false;
            t0 = std::max(t0, r);
        } else {
            if (r < t0) return false;
            t1 = std::min(t1, r);
        }
    }
    const double nx0 = x0 + t0 * dx, ny0 = y0 + t0 * dy;
    x1 = x0 + t1 * dx;
    y1 = y0 + t1 * dy;
    x0 = nx0;
    y0 = ny0;
    return true;
}

}  // namespace

void put_pixel(RgbImage& image, int x, int y, Rgb colour) {
    if (image.contains(x, y)) set(image, x, y, colour);
}

void draw_line(RgbImage& image, double x0, double y0, double x1, double y1, Rgb colour, int thickness) {
    // Endpoints so far apart that their difference overflows (beyond ~1e308) are not drawn.
    if (image.empty() || !std::isfinite(x1 - x0) || !std::isfinite(y1 - y0)) return;
    thickness = std::clamp(thickness, 1, std::max(image.width, image.height));
    // The pen reaches (thickness - 1) / 2 px left/up and thickness / 2 px right/down of the
    // line; clipping to the image grown by that margin keeps every visible pixel and bounds
    // the loop by the image size however far away the endpoints are.
    const double margin = thickness / 2 + 1;
    if (!clip_segment(x0, y0, x1, y1, -margin, -margin, image.width - 1 + margin, image.height - 1 + margin)) return;
    const int lo = -(thickness - 1) / 2, hi = thickness / 2;
    const double dx = x1 - x0, dy = y1 - y0;
    const int steps = static_cast<int>(std::ceil(std::max(std::abs(dx), std::abs(dy))));
    for (int i = 0; i <= steps; ++i) {
        const double t = steps == 0 ? 0.0 : static_cast<double>(i) / steps;
        const auto px = static_cast<long long>(std::floor(x0 + t * dx + 0.5));
        const auto py = static_cast<long long>(std::floor(y0 + t * dy + 0.5));
        if (thickness == 1) {
            if (px >= 0 && py >= 0 && px < image.width && py < image.height)
                set(image, static_cast<int>(px), static_cast<int>(py), colour);
        } else {
            fill_rect(image, px + lo, py + lo, px + hi + 1, py + hi + 1, colour);
        }
    }
}

void draw_cross(RgbImage& image, double x, double y, int half_size, Rgb colour) {
    if (half_size < 0) return;
    draw_line(image, x - half_size, y, x + half_size, y, colour);
    draw_line(image, x, y - half_size, x, y + half_size, colour);
}

void draw_circle(RgbImage& image, double cx, double cy, double radius, Rgb colour) {
    if (image.empty() || !std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(radius) || radius < 0.0) return;
    // Row by row: the pixels of a row whose centres lie in the annulus r ± 0.5 form one run
    // (where the row misses the inner disk) or two. Cost is bounded by the image, not r.
    const double ro = radius + 0.5, ri = radius - 0.5;
    const double ylo = std::max(std::ceil(cy - ro), 0.0);
    const double yhi = std::min(std::floor(cy + ro), image.height - 1.0);
    for (double yd = ylo; yd <= yhi; yd += 1.0) {
        const double dy = yd - cy;
        const double outer2 = ro * ro - dy * dy;
        if (outer2 < 0.0) continue;
        const double xo = std::sqrt(outer2);
        const double xi = (ri > 0.0 && std::abs(dy) < ri) ? std::sqrt(ri * ri - dy * dy) : -1.0;
        const auto run = [&](double a, double b) {
            a = std::max(std::ceil(a), 0.0);
            b = std::min(std::floor(b), image.width - 1.0);
            for (double xd = a; xd <= b; xd += 1.0) set(image, static_cast<int>(xd), static_cast<int>(yd), colour);
        };
        if (xi < 0.0) {
            run(cx - xo, cx + xo);
        } else {
            run(cx - xo, cx - xi);
            run(cx + xi, cx + xo);
        }
    }
}

void draw_text(RgbImage& image, int x, int y, std::string_view text, Rgb colour, int scale) {
    if (image.empty()) return;
    scale = std::clamp(scale, 1, 64);
    long long cursor_x = x, cursor_y = y;
    for (const char ch : text) {
        if (ch == '\n') {
            cursor_x = x;
            cursor_y += static_cast<long long>(kFontLineHeight) * scale;
            continue;
        }
        const auto uc = static_cast<unsigned char>(ch);
        const int glyph = (uc >= 32 && uc <= 126) ? uc - 32 : '?' - 32;
        // Skip glyphs wholly outside; the rest are clipped pixel block by block.
        if (cursor_x < image.width && cursor_y < image.height && cursor_x + 5LL * scale > 0 &&
            cursor_y + 7LL * scale > 0) {
            for (int row = 0; row < 7; ++row) {
                const std::uint8_t bits = kFont[glyph][row];
                for (int col = 0; col < 5; ++col) {
                    if (!(bits & (0x10 >> col))) continue;
                    const long long px = cursor_x + static_cast<long long>(col) * scale;
                    const long long py = cursor_y + static_cast<long long>(row) * scale;
                    fill_rect(image, px, py, px + scale, py + scale, colour);
                }
            }
        }
        cursor_x += static_cast<long long>(kFontAdvance) * scale;
    }
}

int text_width(std::string_view text, int scale) {
    scale = std::clamp(scale, 1, 64);
    std::size_t longest = 0, current = 0;
    for (const char ch : text) {
        current = ch == '\n' ? 0 : current + 1;
        longest = std::max(longest, current);
    }
    if (longest == 0) return 0;
    const long long w = static_cast<long long>(longest) * kFontAdvance * scale - scale;
    return static_cast<int>(std::min<long long>(w, 1LL << 30));
}

}  // namespace teleaid
