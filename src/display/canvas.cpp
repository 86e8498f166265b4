#include "teleaid/display/canvas.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace teleaid {

Rect intersect(const Rect& a, const Rect& b) {
    const int x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
    const int x1 = std::min(a.right(), b.right()), y1 = std::min(a.bottom(), b.bottom());
    if (x1 <= x0 || y1 <= y0) return Rect{};
    return Rect{x0, y0, x1 - x0, y1 - y0};
}

Rect bounding_union(const Rect& a, const Rect& b) {
    if (a.empty()) return b;
    if (b.empty()) return a;
    const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
    return Rect{x0, y0, std::max(a.right(), b.right()) - x0, std::max(a.bottom(), b.bottom()) - y0};
}

void Canvas::mark(int x0, int y0, int x1, int y1) {
    touched_ = bounding_union(touched_, Rect{x0, y0, x1 - x0 + 1, y1 - y0 + 1});
}

void Canvas::span(int y, int x0, int x1, std::uint32_t pixel) {
    std::uint8_t* p = view_.at(x0, y);
    const int n = x1 - x0 + 1;
    switch (view_.format.bytes_per_pixel) {
        case 4: {
            const auto v = static_cast<std::uint32_t>(pixel);
            for (int i = 0; i < n; ++i) std::memcpy(p + 4 * i, &v, 4);
            break;
        }
        case 2: {
            const auto v = static_cast<std::uint16_t>(pixel);
            for (int i = 0; i < n; ++i) std::memcpy(p + 2 * i, &v, 2);
            break;
        }
        default:
            for (int i = 0; i < n; ++i) store_pixel(p + 3 * i, 3, pixel);
            break;
    }
}

void Canvas::put(int x, int y, std::uint32_t pixel) {
    if (!clip_.contains(x, y)) return;
    store_pixel(view_.at(x, y), view_.format.bytes_per_pixel, pixel);
    mark(x, y, x, y);
}

void Canvas::fill_rect(Rect r, std::uint32_t pixel) {
    r = intersect(r, clip_);
    if (r.empty()) return;
    for (int y = r.y; y < r.bottom(); ++y) span(y, r.x, r.right() - 1, pixel);
    mark(r.x, r.y, r.right() - 1, r.bottom() - 1);
}

void Canvas::fill_mask(int x, int y, const std::uint8_t* bits, int bytes_per_row, int w, int h, std::uint32_t pixel) {
    const Rect r = intersect(Rect{x, y, w, h}, clip_);
    if (r.empty()) return;
    const int bpp = view_.format.bytes_per_pixel;
    for (int py = r.y; py < r.bottom(); ++py) {
        const std::uint8_t* row = bits + static_cast<std::ptrdiff_t>(py - y) * bytes_per_row;
        std::uint8_t* out = view_.at(0, py);
        for (int px = r.x; px < r.right(); ++px) {
            const int gx = px - x;
            if (!(row[gx >> 3] & (0x80 >> (gx & 7)))) continue;
            if (bpp == 4)
                std::memcpy(out + 4 * px, &pixel, 4);
            else
                store_pixel(out + static_cast<std::ptrdiff_t>(px) * bpp, bpp, pixel);
        }
    }
    mark(r.x, r.y, r.right() - 1, r.bottom() - 1);
}

void Canvas::frame_rect(Rect r, int width, std::uint32_t pixel) {
    if (r.empty() || width <= 0) return;
    width = std::min({width, (r.w + 1) / 2, (r.h + 1) / 2});
    fill_rect(Rect{r.x, r.y, r.w, width}, pixel);
    fill_rect(Rect{r.x, r.bottom() - width, r.w, width}, pixel);
    fill_rect(Rect{r.x, r.y + width, width, r.h - 2 * width}, pixel);
    fill_rect(Rect{r.right() - width, r.y + width, width, r.h - 2 * width}, pixel);
}

void Canvas::line(Point2 a, Point2 b, std::uint32_t pixel) {
    if (clip_.empty() || !std::isfinite(a.x) || !std::isfinite(a.y) || !std::isfinite(b.x) || !std::isfinite(b.y))
        return;
    // Liang–Barsky against the clip rectangle (pixel centres), widened by half a pixel.
    const double xmin = clip_.x - 0.5, xmax = clip_.right() - 0.5, ymin = clip_.y - 0.5, ymax = clip_.bottom() - 0.5;
    double t0 = 0.0, t1 = 1.0;
    const double dx = b.x - a.x, dy = b.y - a.y;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {a.x - xmin, xmax - a.x, a.y - ymin, ymax - a.y};
    for (int i = 0; i < 4; ++i) {
        if (p[i] == 0.0) {
            if (q[i] < 0.0) return;
            continue;
        }
        const double t = q[i] / p[i];
        if (p[i] < 0.0)
            t0 = std::max(t0, t);
        else
            t1 = std::min(t1, t);
        if (t0 > t1) return;
    }
    int x0 = static_cast<int>(std::lround(a.x + t0 * dx)), y0 = static_cast<int>(std::lround(a.y + t0 * dy));
    const int x1 = static_cast<int>(std::lround(a.x + t1 * dx)), y1 = static_cast<int>(std::lround(a.y + t1 * dy));
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    const int ddx = std::abs(x1 - x0), ddy = -std::abs(y1 - y0);
    int err = ddx + ddy;
    const int bpp = view_.format.bytes_per_pixel;
    for (;;) {
        if (clip_.contains(x0, y0)) {
            store_pixel(view_.at(x0, y0), bpp, pixel);
            mark(x0, y0, x0, y0);
        }
        if (x0 == x1 && y0 == y1) break;
        const int e2 = 2 * err;
        if (e2 >= ddy) {
            err += ddy;
            x0 += sx;
        }
        if (e2 <= ddx) {
            err += ddx;
            y0 += sy;
        }
    }
}

void Canvas::thick_line(Point2 a, Point2 b, double width, std::uint32_t pixel) {
    if (!(width > 0.0)) return;
    const double dx = b.x - a.x, dy = b.y - a.y, len = std::hypot(dx, dy);
    const double h = 0.5 * width;
    if (!std::isfinite(len)) return;
    if (len < 1e-9) {
        const Point2 q[4] = {{a.x - h, a.y - h}, {a.x + h, a.y - h}, {a.x + h, a.y + h}, {a.x - h, a.y + h}};
        fill_convex(q, 4, pixel);
        return;
    }
    const double nx = -dy / len * h, ny = dx / len * h;
    const Point2 q[4] = {{a.x + nx, a.y + ny}, {b.x + nx, b.y + ny}, {b.x - nx, b.y - ny}, {a.x - nx, a.y - ny}};
    fill_convex(q, 4, pixel);
}

void Canvas::fill_convex(const Point2* pts, int count, std::uint32_t pixel) {
    if (count < 3 || clip_.empty()) return;
    double ymin = pts[0].y, ymax = pts[0].y;
    for (int i = 0; i < count; ++i) {
        if (!std::isfinite(pts[i].x) || !std::isfinite(pts[i].y)) return;
        ymin = std::min(ymin, pts[i].y);
        ymax = std::max(ymax, pts[i].y);
    }
    const int row0 = static_cast<int>(std::max<double>(clip_.y, std::ceil(ymin)));
    const int row1 = static_cast<int>(std::min<double>(clip_.bottom() - 1, std::floor(ymax)));
    for (int y = row0; y <= row1; ++y) {
        double left = 1e300, right = -1e300;
        for (int i = 0; i < count; ++i) {
            const Point2 p = pts[i], q = pts[(i + 1) % count];
            const double lo = std::min(p.y, q.y), hi = std::max(p.y, q.y);
            if (y < lo || y > hi) continue;
            if (hi - lo < 1e-12) {  // a horizontal edge on this row: both ends are in
                left = std::min({left, p.x, q.x});
                right = std::max({right, p.x, q.x});
                continue;
            }
            const double x = p.x + (q.x - p.x) * (y - p.y) / (q.y - p.y);
            left = std::min(left, x);
            right = std::max(right, x);
        }
        if (left > right) continue;
        const double l = std::max<double>(clip_.x, std::ceil(left - 1e-9));
        const double r = std::min<double>(clip_.right() - 1, std::floor(right + 1e-9));
        if (l > r) continue;
        const int xl = static_cast<int>(l), xr = static_cast<int>(r);
        span(y, xl, xr, pixel);
        mark(xl, y, xr, y);
    }
}

}  // namespace teleaid
