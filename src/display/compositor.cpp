// The operator's screen: layout, video, aid elements, signs and the text region.
#include "teleaid/display/compositor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <type_traits>

#include <spdlog/spdlog.h>

#include "teleaid/image/frame.hpp"

namespace teleaid {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr std::int64_t kContrastShownNs = 3'000'000'000;  // contrast readout after a change
constexpr int kLeftColumns = 41;                          // translation and orientation text
constexpr int kRateColumns = 13;                          // the frame-rate readout, in label-font cells

std::uint64_t fnv1a(const char* s, Rgb c) {
    std::uint64_t h = 1469598103934665603ull;
    for (; *s; ++s) h = (h ^ static_cast<unsigned char>(*s)) * 1099511628211ull;
    for (const std::uint8_t b : {c.r, c.g, c.b}) h = (h ^ b) * 1099511628211ull;
    return h | 1;  // never 0: 0 means "nothing drawn yet"
}

// A value as printed with `decimals` decimals, without "-0.00".
double shown(double v, int decimals) {
    const double unit = std::pow(10.0, -decimals);
    return std::abs(v) < 0.5 * unit ? 0.0 : v;
}

bool contains(const Rect& outer, const Rect& inner) {
    return inner.x >= outer.x && inner.y >= outer.y && inner.right() <= outer.right() &&
           inner.bottom() <= outer.bottom();
}

void grow(RowSpan& span, const Rect& r) {
    if (r.empty()) return;
    span.begin = std::min(span.begin, r.y);
    span.end = std::max(span.end, r.bottom());
}

}  // namespace

Compositor::Compositor(const DisplayParams& display, const CameraModel& camera, const TargetModel& target)
    : Compositor(display, camera, target, Font::load_or_builtin(display.font, 4),
                 Font::load_or_builtin(display.label_font, 2)) {}

Compositor::Compositor(const DisplayParams& display, const CameraModel& camera, const TargetModel& target, Font font,
                       Font label_font)
    : display_(display), camera_(camera), target_(target), font_(std::move(font)), label_font_(std::move(label_font)) {}

void Compositor::invalidate() {
    for (auto& b : buffers_) b = BufferRecord{};
}

OverlayLayout Compositor::layout_for(int screen_width, int screen_height, int video_width, int video_height) const {
    OverlayLayout l;
    l.screen = Rect{0, 0, screen_width, screen_height};
    const Font& tf = screen_width >= 80 * font_.width() ? font_ : label_font_;
    const int band = std::min(screen_height / 2, 2 * tf.height());
    l.text = Rect{0, screen_height - band, screen_width, band};
    l.aid_area = Rect{0, 0, screen_width, screen_height - band};
    if (display_.layout == DisplayParams::Layout::paper) {
        // Figure 6.2-2: the scene full-screen at an integer scale, the wrist view 1:1 in a corner.
        const int scene_w = scene_width_ > 0 ? scene_width_ : video_width;
        const int scene_h = scene_height_ > 0 ? scene_height_ : video_height;
        l.scene_scale =
            scene_w > 0 && scene_h > 0 ? std::max(1, std::min(l.aid_area.w / scene_w, l.aid_area.h / scene_h)) : 1;
        l.scene = Rect{(screen_width - scene_w * l.scene_scale) / 2,
                       std::max(0, (l.aid_area.h - scene_h * l.scene_scale) / 2), scene_w * l.scene_scale,
                       scene_h * l.scene_scale};
        l.scale = 1;
        const bool right = display_.wrist_corner == DisplayParams::Corner::upper_right ||
                           display_.wrist_corner == DisplayParams::Corner::lower_right;
        const bool lower = display_.wrist_corner == DisplayParams::Corner::lower_right ||
                           display_.wrist_corner == DisplayParams::Corner::lower_left;
        const Rect area = intersect(l.scene, l.aid_area);
        l.video = Rect{right ? area.right() - video_width : area.x, lower ? area.bottom() - video_height : area.y,
                       video_width, video_height};
    }
    const bool paper = display_.layout == DisplayParams::Layout::paper;
    const bool wrist = display_.layout == DisplayParams::Layout::wrist;
    if (!paper) {
        l.scale = wrist && video_width > 0 && video_height > 0
                      ? std::max(1, std::min(l.aid_area.w / video_width, l.aid_area.h / video_height))
                      : std::max(1, display_.video_scale);
        const int w = video_width * l.scale, h = video_height * l.scale;
        l.video.w = w;
        l.video.h = h;
        l.video.x = display_.video_x >= 0 && !wrist ? display_.video_x : (screen_width - w) / 2;
        l.video.y = display_.video_y >= 0 && !wrist ? display_.video_y : std::max(0, (l.aid_area.h - h) / 2);
    }
    const TShape& t = l.t_shape;
    const double max_px = 100.0;  // a nominal reach for placement (AidParams may differ)
    if (wrist || paper) {
        // Over the picture's lower corners, each reticle's whole reach inside it: the target the
        // operator steers to sits near the middle at the goal.
        const Rect vis = intersect(l.video, l.aid_area);
        const double margin = 16.0;
        const double t_half_w = max_px + 0.5 * t.bar_length + t.gap + t.outline + 1.0;
        const double t_below = max_px + 0.5 * t.bar_thickness + t.gap + t.outline + 1.0;
        const double cross_reach = max_px + l.crosshair_arm_px + 4.0;
        l.orientation_anchor =
            Point2{std::round(vis.x + margin + t_half_w) - 0.5, std::round(vis.bottom() - margin - t_below) - 0.5};
        l.translation_centre =
            Point2{std::round(vis.right() - margin - cross_reach), std::round(vis.bottom() - margin - cross_reach)};
        l.reticles_beside_video = false;
        return l;
    }
    // Reticles beside the video when the margins are wide enough, else over it (as in 1990).
    const double need = 2.0 * max_px + t.bar_length + 2.0 * (t.gap + t.outline + 1.0) + 16.0;
    const Rect vis = intersect(l.video, l.aid_area);
    const double cy = vis.empty() ? 0.5 * l.aid_area.h : vis.y + 0.5 * vis.h;
    const double left_margin = std::max(0, vis.x), right_margin = std::max(0, screen_width - vis.right());
    const double ox = left_margin >= need ? 0.5 * left_margin : vis.x + 0.2 * vis.w;
    const double tx = right_margin >= need ? screen_width - 0.5 * right_margin : vis.x + 0.8 * vis.w;
    // The anchor sits between pixel centres so the T covers whole pixels at zero error.
    l.orientation_anchor = Point2{std::round(ox) - 0.5, std::round(cy + 0.5 * t.stem_height) - 0.5};
    l.translation_centre = Point2{std::round(tx), std::round(cy)};
    l.reticles_beside_video = left_margin >= need && right_margin >= need;
    return l;
}

void Compositor::relayout(int sw, int sh, int vw, int vh, const PixelFormat& format) {
    layout_ = layout_for(sw, sh, vw, vh);
    text_font_ = sw >= 80 * font_.width() ? &font_ : &label_font_;
    converter_ = GreyConverter(format);
    layout_key_[0] = sw;
    layout_key_[1] = sh;
    layout_key_[2] = vw;
    layout_key_[3] = vh;
    layout_key_[4] = scene_width_;
    layout_key_[5] = scene_height_;
    invalidate();
    if (layout_.video.bottom() > layout_.aid_area.bottom() || layout_.video.right() > sw || layout_.video.x < 0)
        spdlog::warn(
            "display: the {}x{} camera view at scale {} does not fit the {}x{} screen above the text region; "
            "it is cut at the edges",
            vw, vh, layout_.scale, sw, sh);
}

Rect Compositor::field_rect(Field f) const {
    const Font& tf = *text_font_;
    const Rect& t = layout_.text;
    const int pad = tf.width() / 2;
    const int rate_w = kRateColumns * label_font_.width();
    const int right_x = pad + (kLeftColumns + 1) * tf.width();
    const int rate_x = t.right() - rate_w - pad;
    const int half = t.h / 2;
    switch (f) {
        case kTranslation: return Rect{pad, t.y, kLeftColumns * tf.width(), half};
        case kOrientation: return Rect{pad, t.y + half, kLeftColumns * tf.width(), t.h - half};
        case kState: return Rect{right_x, t.y, std::max(0, rate_x - right_x), half};
        case kGoal: return Rect{right_x, t.y + half, std::max(0, rate_x - right_x), t.h - half};
        case kRateTop: return Rect{rate_x, t.y + half - label_font_.height(), rate_w, label_font_.height()};
        case kRateBottom: return Rect{rate_x, t.y + half, rate_w, label_font_.height()};
        case kFieldCount: break;
    }
    return Rect{};
}

void Compositor::format_fields(const AidFrame& aid) {
    auto set = [&](Field f, Rgb colour, const char* fmt, auto... args) {
        FieldText& ft = fields_[f];
        std::snprintf(ft.text.data(), ft.text.size(), fmt, args...);
        ft.colour = colour;
        ft.hash = fnv1a(ft.text.data(), colour);
    };
    // Without the aid the error is not shown in any form (its colour says "within tolerance" too).
    const bool pose = aid.has_error && !aid.video_only;
    const Rgb value_colour = pose && aid.within_tolerance ? aid_colour::kWithin : aid_colour::kText;
    if (!aid.aid.translation_text || aid.video_only)
        set(kTranslation, aid_colour::kText, "%s", "");
    else if (pose) {
        const Eigen::Vector3d cm = aid.error.translation_mm / 10.0;
        set(kTranslation, value_colour, "X %+7.2f cm  Y %+7.2f cm  Z %+7.2f cm", shown(cm.x(), 2), shown(cm.y(), 2),
            shown(cm.z(), 2));
    } else
        set(kTranslation, aid_colour::kTextDim, "%s", "X    --- cm  Y    --- cm  Z    --- cm");
    if (!aid.aid.orientation_text || aid.video_only)
        set(kOrientation, aid_colour::kText, "%s", "");
    else if (pose) {
        const PitchYawRoll& r = aid.error.rotation;
        set(kOrientation, value_colour, "Pitch %+6.1f\u00b0  Yaw %+6.1f\u00b0  Roll %+6.1f\u00b0",
            shown(r.pitch * kRadToDeg, 1), shown(r.yaw * kRadToDeg, 1), shown(r.roll * kRadToDeg, 1));
    } else
        set(kOrientation, aid_colour::kTextDim, "%s", "Pitch   ---\u00b0  Yaw   ---\u00b0  Roll   ---\u00b0");

    const TrackResult& t = aid.track;
    const double lost_s =
        t.lost_since_ns > 0 && aid.now_ns > t.lost_since_ns ? 1e-9 * double(aid.now_ns - t.lost_since_ns) : 0.0;
    if (!aid.camera_ok)
        set(kState, aid_colour::kAlarm, "%s", "NO CAMERA");
    else if (t.state == TrackerState::kNotTracking)
        set(kState, aid_colour::kTextDim, "%s", "NOT TRACKING");
    else if (t.found && t.degraded)
        set(kState, aid_colour::kWarn, "%s", "TRACKING on 4 of 5");
    else if (t.found)
        set(kState, aid_colour::kWithin, "%s", "TRACKING");
    else if (t.lost_since_ns > 0)
        set(kState, aid_colour::kAlarm, "LOST %.1f s, searching", lost_s);
    else
        set(kState, aid_colour::kWarn, "%s", "ACQUIRING");

    if (aid.has_goal) {
        char name[sizeof aid.goal_name + 1] = {};
        std::memcpy(name, aid.goal_name.data(), aid.goal_name.size());
        set(kGoal, aid_colour::kText, "Goal: %s", name[0] ? name : "(unnamed)");
    } else
        set(kGoal, aid_colour::kTextDim, "%s", "No goal set");

    set(kRateTop, aid_colour::kTextDim, "%5.1f fps", aid.fps);
    if (aid.dropped > 0)
        set(kRateBottom, aid_colour::kTextDim, "%5.1f ms %llud", aid.latency_ms,
            static_cast<unsigned long long>(aid.dropped));
    else
        set(kRateBottom, aid_colour::kTextDim, "%5.1f ms", aid.latency_ms);
}

void Compositor::draw_video(ImageView video, const PixelView& screen) const {
    const Rect vis = intersect(layout_.video, layout_.aid_area);
    if (vis.empty()) return;
    const int s = layout_.scale, bpp = screen.format.bytes_per_pixel;
    if (video.empty()) {
        Canvas c(screen);
        c.fill_rect(vis, c.pack(aid_colour::kBackground));
        return;
    }
    for (int y = vis.y; y < vis.bottom(); ++y) {
        const int dy = y - layout_.video.y;
        std::uint8_t* out = screen.at(vis.x, y);
        if (s > 1 && dy % s != 0 && y > vis.y) {
            std::memcpy(out, screen.at(vis.x, y - 1), static_cast<std::size_t>(vis.w) * bpp);
            continue;
        }
        converter_.convert_scaled(video.row(dy / s), out, vis.x - layout_.video.x, vis.w, s);
    }
}

void Compositor::draw_signs(Canvas& canvas, const AidFrame& aid) {
    const Rect vis = intersect(layout_.video, layout_.aid_area);
    if (vis.empty()) return;
    char text[96];
    int line = 0;
    const int h = font_.height() + 8;
    // In the margin above the picture where there is room for two signs, over it otherwise.
    const bool above = vis.y >= 2 * (h + 6) + 20;
    auto sign = [&](Rgb bg, Rgb fg) {
        const int w = font_.text_width(text) + font_.width();
        const int y = above ? vis.y - 14 - (line + 1) * (h + 6) + 6 : vis.y + 12 + line * (h + 6);
        const Rect box{vis.x + (vis.w - w) / 2, y, w, h};
        canvas.fill_rect(Rect{box.x - 2, box.y - 2, box.w + 4, box.h + 4}, canvas.pack(aid_colour::kHalo));
        canvas.fill_rect(box, canvas.pack(bg));
        TextStyle style;
        style.foreground = canvas.pack(fg);
        draw_text(canvas, font_, box.x + font_.width() / 2, box.y + 4, text, style);
        ++line;
    };
    const TrackResult& t = aid.track;
    if (!aid.camera_ok) {
        std::snprintf(text, sizeof text, "%s", "NO CAMERA - picture frozen");
        sign(aid_colour::kAlarm, Rgb{255, 255, 255});
    }
    if (t.state != TrackerState::kNotTracking && !t.found && t.lost_since_ns > 0) {
        const double lost_s = aid.now_ns > t.lost_since_ns ? 1e-9 * double(aid.now_ns - t.lost_since_ns) : 0.0;
        std::snprintf(text, sizeof text, "TARGET LOST %.1f s", lost_s);
        sign(aid_colour::kAlarm, Rgb{255, 255, 255});
    }
    if (aid.has_error && aid.within_tolerance) {
        // A green frame round the picture and a plain-words sign: seen without looking for it.
        const Rect frame{vis.x - 6, vis.y - 6, vis.w + 12, vis.h + 12};
        canvas.frame_rect(intersect(frame, layout_.aid_area), 6, canvas.pack(aid_colour::kWithin));
        std::snprintf(text, sizeof text, "%s", "WITHIN TOLERANCE");
        sign(aid_colour::kWithin, Rgb{0, 0, 0});
    }
    if (aid.now_ns - contrast_changed_ns_ < kContrastShownNs && contrast_changed_ns_ != 0) {
        std::snprintf(text, sizeof text, "Threshold offset %+d   Min contrast %d", aid.threshold_offset,
                      aid.min_contrast);
        sign(Rgb{40, 40, 40}, aid_colour::kText);
    }
}

void Compositor::set_scene(const YCbCrView& scene, const char* sign) {
    scene_ = scene;
    scene_sign_ = sign != nullptr ? sign : "NO SCENE CAMERA";
    if (scene.empty()) return;  // the last size stays: the layout does not jump when the camera drops out
    scene_width_ = scene.width;
    scene_height_ = scene.height;
    if (scene_row_.size() < static_cast<std::size_t>(scene.width))
        scene_row_.resize(static_cast<std::size_t>(scene.width));
}

// The scene's pixels (image/yuv.hpp's rgb_from_ycbcr), each a scene_scale × scene_scale block
// (nearest neighbour).
void Compositor::draw_scene(Canvas& canvas, const PixelView& screen) {
    const Rect area = intersect(layout_.scene, layout_.aid_area);
    if (area.empty()) return;
    if (scene_.empty()) {
        canvas.fill_rect(area, canvas.pack(Rgb{40, 40, 40}));
        TextStyle style;
        style.foreground = canvas.pack(aid_colour::kWarn);
        const char* text = scene_sign_;
        // In the corner across from the wrist view.
        const DisplayParams::Corner k = display_.wrist_corner;
        const bool wrist_right = k == DisplayParams::Corner::upper_right || k == DisplayParams::Corner::lower_right;
        const bool wrist_lower = k == DisplayParams::Corner::lower_right || k == DisplayParams::Corner::lower_left;
        const int x = wrist_right ? area.x + font_.width() : area.right() - font_.text_width(text) - font_.width();
        const int y = wrist_lower ? area.y + font_.height() : area.bottom() - 2 * font_.height();
        draw_text(canvas, font_, x, y, text, style);
        return;
    }
    const int s = layout_.scene_scale, bpp = screen.format.bytes_per_pixel;
    const PixelFormat& f = screen.format;
    // 32-bit pixels with 8-bit channels (XRGB8888 and the like): packed by shifts, stored whole.
    const bool fast32 = bpp == 4 && f.red.length == 8 && f.green.length == 8 && f.blue.length == 8;
    const std::uint32_t opaque = f.transp.length > 0 ? ((1u << f.transp.length) - 1u) << f.transp.offset : 0u;
    const int first_sx = (area.x - layout_.scene.x) / s, last_sx = (area.right() - 1 - layout_.scene.x) / s;
    // The wrist view covers part of the scene: those pixels are not drawn twice.
    const Rect wrist = intersect(layout_.video, area);
    int converted_row = -1;
    for (int y = area.y; y < area.bottom(); ++y) {
        const int sy = std::min((y - layout_.scene.y) / s, scene_.height - 1);
        std::uint8_t* out = screen.at(area.x, y);
        if (sy == converted_row) {
            std::memcpy(out, screen.at(area.x, y - 1), static_cast<std::size_t>(area.w) * bpp);
            continue;
        }
        // Any layout (image/yuv.hpp): luma y_step apart, chroma shared by two columns, c_step apart;
        // the camera layouts with their steps as constants (the compiler then vectorises less
        // than it could, but drops the multiplies).
        const YCbCrView& v = scene_;
        const std::uint8_t* yr = v.y + static_cast<std::ptrdiff_t>(sy) * v.y_stride;
        const std::ptrdiff_t c_row = static_cast<std::ptrdiff_t>(sy >> v.c_row_shift) * v.c_stride;
        const std::uint8_t* cbr = v.grey() ? nullptr : v.cb + c_row;
        const std::uint8_t* crr = v.grey() ? nullptr : v.cr + c_row;
        const int sx_end = std::min(last_sx + 1, v.width);
        const auto pack = [&](Rgb c) {
            return fast32 ? (std::uint32_t{c.r} << f.red.offset) | (std::uint32_t{c.g} << f.green.offset) |
                                (std::uint32_t{c.b} << f.blue.offset) | opaque
                          : pack_colour(f, c);
        };
        const auto convert = [&](auto y_step, auto c_step) {
            for (int sx = first_sx; sx < sx_end; ++sx) {
                const int luma = yr[static_cast<std::ptrdiff_t>(sx) * y_step];
                const std::ptrdiff_t ci = static_cast<std::ptrdiff_t>(sx / 2) * c_step;
                scene_row_[static_cast<std::size_t>(sx)] = pack(rgb_from_ycbcr(luma, cbr[ci], crr[ci]));
            }
        };
        if (!cbr) {
            for (int sx = first_sx; sx < sx_end; ++sx) {
                const auto luma = yr[static_cast<std::ptrdiff_t>(sx) * v.y_step];
                scene_row_[static_cast<std::size_t>(sx)] = pack(Rgb{luma, luma, luma});
            }
        } else if (v.y_step == 1 && v.c_step == 1) {
            convert(std::integral_constant<int, 1>{}, std::integral_constant<int, 1>{});  // I420
        } else if (v.y_step == 1 && v.c_step == 2) {
            convert(std::integral_constant<int, 1>{}, std::integral_constant<int, 2>{});  // NV12
        } else if (v.y_step == 2 && v.c_step == 4) {
            convert(std::integral_constant<int, 2>{}, std::integral_constant<int, 4>{});  // YUYV
        } else {
            convert(v.y_step, v.c_step);
        }
        // Each scene pixel as a run of s screen pixels, around the wrist view. Everything the
        // loop reads is a local copy: its byte stores could alias any member.
        const auto put = [row = scene_row_.data(), out, scene_x = layout_.scene.x, last = v.width - 1, s, bpp, fast32,
                          area_x = area.x](int x_begin, int x_end) {
            if (x_begin >= x_end) return;
            int sx = std::min((x_begin - scene_x) / s, last);
            std::uint8_t* p = out + static_cast<std::ptrdiff_t>(x_begin - area_x) * bpp;
            for (int x = x_begin; x < x_end; ++sx) {
                // Past the scene's last column (an area wider than the scene) that column repeats.
                const int run_end = sx >= last ? x_end : std::min(x_end, scene_x + (sx + 1) * s);
                const std::uint32_t px = row[std::min(sx, last)];
                if (fast32) {
                    for (; x < run_end; ++x, p += 4) std::memcpy(p, &px, 4);
                } else {
                    for (; x < run_end; ++x, p += bpp) store_pixel(p, bpp, px);
                }
            }
        };
        if (y >= wrist.y && y < wrist.bottom()) {
            put(area.x, wrist.x);
            put(wrist.right(), area.right());
        } else {
            put(area.x, area.right());
        }
        converted_row = sy;
    }
}

RowSpan Compositor::draw(ImageView video, const AidFrame& aid, const PixelView& screen, int buffer) {
    const int vw = video.empty() ? camera_.width : video.width, vh = video.empty() ? camera_.height : video.height;
    if (layout_key_[0] != screen.width || layout_key_[1] != screen.height || layout_key_[2] != vw ||
        layout_key_[3] != vh || layout_key_[4] != scene_width_ || layout_key_[5] != scene_height_ ||
        !(converter_.format() == screen.format))
        relayout(screen.width, screen.height, vw, vh, screen.format);
    BufferRecord& rec = buffers_[static_cast<std::size_t>(std::clamp(buffer, 0, kBuffers - 1))];
    RowSpan changed{screen.height, 0};
    Canvas canvas(screen);
    const std::uint32_t black = canvas.pack(aid_colour::kBackground);
    if (!rec.valid) {
        canvas.fill_rect(layout_.screen, black);
        rec = BufferRecord{};
        rec.valid = true;
        grow(changed, layout_.screen);
    }
    // The contrast readout appears for a while after either control moves.
    if (!contrast_seen_) {
        contrast_seen_ = true;
        last_threshold_offset_ = aid.threshold_offset;
        last_min_contrast_ = aid.min_contrast;
    } else if (aid.threshold_offset != last_threshold_offset_ || aid.min_contrast != last_min_contrast_) {
        last_threshold_offset_ = aid.threshold_offset;
        last_min_contrast_ = aid.min_contrast;
        contrast_changed_ns_ = aid.now_ns != 0 ? aid.now_ns : 1;
    }

    // Erase what the overlay left outside the video in this buffer last time.
    canvas.set_clip(layout_.aid_area);
    for (int i = 0; i < rec.dirty_count; ++i) {
        canvas.fill_rect(rec.dirty[i], black);
        grow(changed, intersect(rec.dirty[i], layout_.aid_area));
    }
    rec.dirty_count = 0;

    if (display_.layout == DisplayParams::Layout::paper) {
        draw_scene(canvas, screen);
        grow(changed, intersect(layout_.scene, layout_.aid_area));
    }
    draw_video(video, screen);
    const Rect vis = intersect(layout_.video, layout_.aid_area);
    grow(changed, vis);

    // The overlay; whatever lands outside the video is remembered for erasing.
    auto record = [&]() {
        const Rect t = canvas.touched();
        canvas.reset_touched();
        if (t.empty() || contains(vis, t)) return;
        grow(changed, t);
        if (rec.dirty_count < kMaxDirty)
            rec.dirty[rec.dirty_count++] = t;
        else
            rec.dirty[kMaxDirty - 1] = bounding_union(rec.dirty[kMaxDirty - 1], t);
    };
    canvas.reset_touched();
    const AidParams& p = aid.aid;
    const TrackResult& track = aid.track;
    const bool aiding = aid.camera_ok && track.state != TrackerState::kNotTracking && !aid.video_only;
    if (aiding) {
        canvas.set_clip(vis);
        if (p.wireframe && aid.has_goal)
            draw_wireframe(canvas, layout_, camera_, target_, aid.T_camera_target_goal, aid_colour::kGoalOutline, true);
        if (p.wireframe && track.found)
            draw_wireframe(canvas, layout_, camera_, target_, track.T_camera_target, aid_colour::kWireframe, false);
        if (p.crosshairs) draw_crosshairs(canvas, layout_, track);
        record();
        canvas.set_clip(layout_.aid_area);
        const PoseError* error = aid.has_error ? &aid.error : nullptr;
        if (p.orientation_reticle) {
            draw_orientation_reticle(canvas, layout_, p, error, aid.within_tolerance, label_font_);
            record();
        }
        if (p.translation_reticle) {
            draw_translation_reticle(canvas, layout_, p, error, label_font_);
            record();
        }
    }
    canvas.set_clip(layout_.aid_area);
    if (!aid.video_only) draw_signs(canvas, aid);
    record();

    // The text region, field by field, where the text changed since this buffer showed it.
    format_fields(aid);
    for (int f = 0; f < kFieldCount; ++f) {
        if (rec.field_hash[f] == fields_[f].hash) continue;
        const Rect r = intersect(field_rect(static_cast<Field>(f)), layout_.text);
        canvas.set_clip(r);
        canvas.fill_rect(r, black);
        TextStyle style;
        style.foreground = canvas.pack(fields_[f].colour);
        const Font& font = (f == kRateTop || f == kRateBottom) ? label_font_ : *text_font_;
        draw_text(canvas, font, r.x, r.y + (r.h - font.height()) / 2, fields_[f].text.data(), style);
        rec.field_hash[f] = fields_[f].hash;
        grow(changed, r);
    }
    if (changed.end <= changed.begin) changed = RowSpan{0, 0};
    return changed;
}

Result<ComposeTimes> Compositor::compose(ImageView video, const AidFrame& aid, Framebuffer& fb) {
    ComposeTimes times;
    times.start_ns = monotonic_ns();
    const RowSpan changed = draw(video, aid, fb.back_buffer(), fb.back_index());
    times.end_ns = monotonic_ns();
    if (auto ok = fb.present(changed); !ok) return ok.error();
    times.shown_ns = fb.shown_ns();
    return times;
}

}  // namespace teleaid
