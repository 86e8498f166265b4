// The six aid elements of paper §3.2 (see overlay.hpp for the sign conventions).
#include "teleaid/display/overlay.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace teleaid {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double clamp_abs(double v, double limit, bool& clamped) {
    if (!std::isfinite(v)) {
        clamped = true;
        return 0.0;
    }
    if (std::abs(v) > limit) {
        clamped = true;
        return std::copysign(limit, v);
    }
    return v;
}

// The T's two convex pieces (crossbar, stem), grown by e, rotated and placed.
void t_quads(const TShape& t, Point2 anchor, const TPlacement& pl, double e, Point2 bar[4], Point2 stem[4]) {
    const double c = std::cos(pl.rotation), s = std::sin(pl.rotation);
    auto place = [&](double x, double y) {
        return Point2{anchor.x + pl.offset.x + c * x - s * y, anchor.y + pl.offset.y + s * x + c * y};
    };
    const double bl = 0.5 * t.bar_length + e, bt = 0.5 * t.bar_thickness + e;
    const double sw = 0.5 * t.stem_width + e, top = -t.stem_height - e;
    bar[0] = place(-bl, -bt);
    bar[1] = place(bl, -bt);
    bar[2] = place(bl, bt);
    bar[3] = place(-bl, bt);
    stem[0] = place(-sw, top);
    stem[1] = place(sw, top);
    stem[2] = place(sw, 0.0);
    stem[3] = place(-sw, 0.0);
}

// Axis-aligned strokes with a one-pixel black halo: every halo first, then every stroke, so a
// halo never cuts into a neighbouring stroke.
class Strokes {
public:
    void hline(int x0, int x1, int y, int half, std::uint32_t colour) {
        if (x1 < x0) std::swap(x0, x1);
        add(Rect{x0, y - half, x1 - x0 + 1, 2 * half + 1}, colour);
    }
    void vline(int x, int y0, int y1, int half, std::uint32_t colour) {
        if (y1 < y0) std::swap(y0, y1);
        add(Rect{x - half, y0, 2 * half + 1, y1 - y0 + 1}, colour);
    }
    void draw(Canvas& c, std::uint32_t halo) const {
        for (int i = 0; i < n_; ++i) c.fill_rect(Rect{r_[i].x - 1, r_[i].y - 1, r_[i].w + 2, r_[i].h + 2}, halo);
        for (int i = 0; i < n_; ++i) c.fill_rect(r_[i], colour_[i]);
    }

private:
    void add(Rect r, std::uint32_t colour) {
        if (n_ == kMax) return;
        r_[n_] = r;
        colour_[n_++] = colour;
    }
    static constexpr int kMax = 8;
    Rect r_[kMax];
    std::uint32_t colour_[kMax] = {};
    int n_ = 0;
};

}  // namespace

TPlacement t_placement(const PoseError& error, const AidParams& aid) {
    TPlacement p;
    const double k = aid.reticle_px_per_deg * kRadToDeg;
    p.offset.x = clamp_abs(error.rotation.yaw * k, aid.reticle_max_px, p.clamped);
    p.offset.y = clamp_abs(-error.rotation.pitch * k, aid.reticle_max_px, p.clamped);
    p.rotation = std::isfinite(error.rotation.roll) ? error.rotation.roll : 0.0;
    return p;
}

BarPlacement bar_placement(const PoseError& error, const AidParams& aid) {
    BarPlacement b;
    b.x_px = clamp_abs(error.translation_mm.x() * aid.bar_px_per_mm, aid.reticle_max_px, b.clamped_x);
    b.y_px = clamp_abs(error.translation_mm.y() * aid.bar_px_per_mm, aid.reticle_max_px, b.clamped_y);
    return b;
}

bool is_within_tolerance(const PoseError& e, const AidParams& aid) {
    const double tol_rad = aid.tolerance_deg / kRadToDeg;
    return e.translation_mm.cwiseAbs().maxCoeff() <= aid.tolerance_mm && std::abs(e.rotation.pitch) <= tol_rad &&
           std::abs(e.rotation.yaw) <= tol_rad && std::abs(e.rotation.roll) <= tol_rad;
}

void draw_crosshairs(Canvas& canvas, const OverlayLayout& layout, const TrackResult& track) {
    const std::uint32_t halo = canvas.pack(aid_colour::kHalo);
    const unsigned valid = track.points_valid ? track.points_valid : (track.found ? 0x1Fu : 0u);
    for (int i = 0; i < kTargetPoints; ++i) {
        if (!(valid & (1u << i))) continue;
        const Point2 p = screen_from_camera(layout, track.points_px[i]);
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || std::abs(p.x) > 1e6 || std::abs(p.y) > 1e6) continue;
        const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
        const double r = track.ring_radius_px[i] > 0.0 ? track.ring_radius_px[i] : 8.0;
        const int arm = static_cast<int>(std::lround(std::clamp(1.5 * r, 8.0, 60.0) * layout.scale));
        const int gap = std::max(2, static_cast<int>(std::lround(0.25 * r * layout.scale)));
        const std::uint32_t colour = canvas.pack(aid_colour::kCrosshair[i]);
        // Four arms around an open centre, so the CCC's own centre stays visible.
        Strokes s;
        s.hline(x - arm, x - gap, y, 0, colour);
        s.hline(x + gap, x + arm, y, 0, colour);
        s.vline(x, y - arm, y - gap, 0, colour);
        s.vline(x, y + gap, y + arm, 0, colour);
        s.draw(canvas, halo);
    }
}

void draw_wireframe(Canvas& canvas, const OverlayLayout& layout, const CameraModel& camera, const TargetModel& target,
                    const Transform& T_camera_target, Rgb colour, bool dashed) {
    const std::uint32_t c = canvas.pack(colour);
    const double width = layout.scale > 1 ? 3.0 : 2.0;
    // Points far outside the lens's field would fold back through the distortion polynomial.
    const double max_r2 = 4.0 * (std::pow(camera.width / camera.fx, 2) + std::pow(camera.height / camera.fy, 2));
    auto project = [&](const Eigen::Vector3d& p_target, Point2& out) {
        const Eigen::Vector3d p = T_camera_target * p_target;
        if (!(p.z() > 1.0)) return false;
        const double x = p.x() / p.z(), y = p.y() / p.z();
        if (x * x + y * y > max_r2) return false;
        out = screen_from_camera(layout, camera.project(p));
        return true;
    };
    int segment = 0;
    auto polyline = [&](auto point_at, int steps) {
        Point2 prev;
        bool have_prev = project(point_at(0.0), prev);
        for (int k = 1; k <= steps; ++k) {
            Point2 cur;
            const bool have = project(point_at(double(k) / steps), cur);
            if (have && have_prev && (!dashed || (segment++ % 2) == 0)) canvas.thick_line(prev, cur, width, c);
            prev = cur;
            have_prev = have;
        }
    };
    // The rectangle through P1..P4, each side sampled so that lens distortion bends it.
    for (int i = 0; i < 4; ++i) {
        const Eigen::Vector3d a = target.points_mm[i], b = target.points_mm[(i + 1) % 4];
        polyline([&](double t) { return Eigen::Vector3d(a + t * (b - a)); }, 16);
    }
    // Each CCC's outer ring.
    const double r = target.ring_outer_radius_mm();
    for (const Eigen::Vector3d& centre : target.points_mm) {
        polyline(
            [&](double t) {
                const double a = 2.0 * std::numbers::pi * t;
                return Eigen::Vector3d(centre + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.0));
            },
            dashed ? 16 : 24);
    }
}

static void draw_caption(Canvas& canvas, const OverlayLayout& layout, const AidParams& aid, Point2 centre,
                         const char* text, const Font& font) {
    if (!layout.reticles_beside_video) return;
    TextStyle style;
    style.foreground = canvas.pack(aid_colour::kTextDim);
    draw_text(canvas, font, static_cast<int>(centre.x) - font.text_width(text) / 2,
              static_cast<int>(centre.y - aid.reticle_max_px) - 24 - font.height(), text, style);
}

void draw_orientation_reticle(Canvas& canvas, const OverlayLayout& layout, const AidParams& aid, const PoseError* error,
                              bool within_tolerance, const Font& label_font) {
    const TShape& t = layout.t_shape;
    const Point2 a = layout.orientation_anchor;
    draw_caption(canvas, layout, aid, Point2{a.x, a.y - 0.5 * t.stem_height}, "ORIENTATION", label_font);
    const std::uint32_t halo = canvas.pack(aid_colour::kHalo);
    const std::uint32_t ref = canvas.pack(error ? aid_colour::kReference : aid_colour::kReferenceIdle);
    // The fixed hollow reference T: the T grown by gap … gap + outline, with a black halo. On
    // each row the grown T is one interval centred on the anchor, so a row is two spans.
    const double outer = t.gap + t.outline;
    auto half_width = [&](int py, double e) {  // of the T grown by e on row py; < 0: not on it
        const double ry = py - a.y;
        double hw = -1.0;
        if (std::abs(ry) <= 0.5 * t.bar_thickness + e) hw = 0.5 * t.bar_length + e;
        if (ry >= -t.stem_height - e && ry <= 0.0) hw = std::max(hw, 0.5 * t.stem_width + e);
        return hw;
    };
    auto ring = [&](int py, double e_out, double e_in, std::uint32_t colour) {
        const double ho = half_width(py, e_out), hi = half_width(py, e_in);
        if (ho < 0.0) return;
        const int l0 = static_cast<int>(std::ceil(a.x - ho)), r1 = static_cast<int>(std::floor(a.x + ho));
        if (hi < 0.0) {
            canvas.fill_rect(Rect{l0, py, r1 - l0 + 1, 1}, colour);
            return;
        }
        const int l1 = static_cast<int>(std::ceil(a.x - hi)), r0 = static_cast<int>(std::floor(a.x + hi));
        canvas.fill_rect(Rect{l0, py, l1 - l0, 1}, colour);
        canvas.fill_rect(Rect{r0 + 1, py, r1 - r0, 1}, colour);
    };
    const int y0 = static_cast<int>(std::floor(a.y - t.stem_height - outer - 1));
    const int y1 = static_cast<int>(std::ceil(a.y + 0.5 * t.bar_thickness + outer + 1));
    for (int y = y0; y <= y1; ++y) {
        ring(y, outer + 1, t.gap - 1, halo);
        ring(y, outer, t.gap, ref);
    }
    if (!error) return;
    const TPlacement pl = t_placement(*error, aid);
    const Rgb fill = within_tolerance ? aid_colour::kWithin : pl.clamped ? aid_colour::kOffScale : aid_colour::kMovingT;
    Point2 bar[4], stem[4];
    t_quads(t, a, pl, 1.0, bar, stem);
    canvas.fill_convex(bar, 4, halo);
    canvas.fill_convex(stem, 4, halo);
    t_quads(t, a, pl, 0.0, bar, stem);
    const std::uint32_t f = canvas.pack(fill);
    canvas.fill_convex(bar, 4, f);
    canvas.fill_convex(stem, 4, f);
}

void draw_translation_reticle(Canvas& canvas, const OverlayLayout& layout, const AidParams& aid, const PoseError* error,
                              const Font& label_font) {
    const int cx = static_cast<int>(std::lround(layout.translation_centre.x));
    const int cy = static_cast<int>(std::lround(layout.translation_centre.y));
    const int arm = layout.crosshair_arm_px;
    draw_caption(canvas, layout, aid, layout.translation_centre, "TRANSLATION", label_font);
    const std::uint32_t halo = canvas.pack(aid_colour::kHalo);
    Rgb ref = aid_colour::kReferenceIdle;
    const char* label = "";
    if (error) {
        const double z = error->translation_mm.z();
        if (std::abs(z) <= aid.tolerance_mm)
            ref = aid_colour::kWithin, label = "Z ok";
        else if (z > 0.0)
            ref = aid_colour::kDepthForward, label = "Z+ move in";
        else
            ref = aid_colour::kDepthBack, label = "Z- back off";
    }
    // The fixed reference crosshair, its colour the sign of the depth error.
    const std::uint32_t rc = canvas.pack(ref);
    Strokes reference;
    reference.hline(cx - arm, cx + arm, cy, 1, rc);
    reference.vline(cx, cy - arm, cy + arm, 1, rc);
    reference.draw(canvas, halo);
    if (*label) {
        TextStyle style;
        style.foreground = rc;
        style.has_outline = true;
        style.outline = halo;
        const int w = label_font.text_width(label);
        draw_text(canvas, label_font, cx - w / 2, cy + static_cast<int>(aid.reticle_max_px) + 14, label, style);
    }
    if (!error) return;
    // The error bars, each ending in a crosspiece at right angles.
    const BarPlacement b = bar_placement(*error, aid);
    const int bx = static_cast<int>(std::lround(b.x_px)), by = static_cast<int>(std::lround(b.y_px));
    const int piece = 12;
    const std::uint32_t cxcol = canvas.pack(b.clamped_x ? aid_colour::kOffScale : aid_colour::kBar);
    const std::uint32_t cycol = canvas.pack(b.clamped_y ? aid_colour::kOffScale : aid_colour::kBar);
    Strokes bars;
    if (bx != 0) {
        bars.hline(cx, cx + bx, cy, 2, cxcol);
        bars.vline(cx + bx, cy - piece, cy + piece, 2, cxcol);
    }
    if (by != 0) {
        bars.vline(cx, cy, cy + by, 2, cycol);
        bars.hline(cx - piece, cx + piece, cy + by, 2, cycol);
    }
    bars.draw(canvas, halo);
    // Redraw the reference's centre over the bars' halos so it stays readable.
    canvas.fill_rect(Rect{cx - 1, cy - 1, 3, 3}, rc);
}

}  // namespace teleaid
