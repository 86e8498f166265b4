// The operator display: geometry read back from pixels (reticles, bars, crosshairs), clipping,
// pixel formats, toggles, the framebuffers, fonts, snapshots and recordings.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <string>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "support/allocation_counter.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/devices/make_framebuffer.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/display/fbdev_framebuffer.hpp"
#include "teleaid/display/file_framebuffer.hpp"
#include "teleaid/display/screen_recorder.hpp"
#include "teleaid/image/y4m.hpp"

namespace teleaid {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string temp_path(const std::string& name) {
    return ::testing::TempDir() + "teleaid_display_" + std::to_string(::getpid()) + "_" + name;
}

bool same(Rgb a, Rgb b) { return a.r == b.r && a.g == b.g && a.b == b.b; }

// A screen in memory with guard bytes past every row and after the last one.
struct GuardedScreen {
    static constexpr std::uint8_t kGuard = 0xA5;
    static constexpr int kPad = 12;
    std::vector<std::uint8_t> bytes;
    PixelView view;

    GuardedScreen(int w, int h, PixelFormat f) {
        const int line = w * f.bytes_per_pixel + kPad;
        bytes.assign(static_cast<std::size_t>(line) * h + 64, kGuard);
        view = PixelView{bytes.data(), w, h, line, f};
    }
    bool guards_intact() const {
        const int packed = view.width * view.format.bytes_per_pixel;
        for (int y = 0; y < view.height; ++y)
            for (int i = packed; i < view.line_length; ++i)
                if (bytes[static_cast<std::size_t>(y) * view.line_length + i] != kGuard) return false;
        for (std::size_t i = static_cast<std::size_t>(view.line_length) * view.height; i < bytes.size(); ++i)
            if (bytes[i] != kGuard) return false;
        return true;
    }
    int count(Rgb c, Rect r = Rect{0, 0, 1 << 20, 1 << 20}) const {
        r = intersect(r, Rect{0, 0, view.width, view.height});
        int n = 0;
        for (int y = r.y; y < r.bottom(); ++y)
            for (int x = r.x; x < r.right(); ++x) n += same(view.rgb_at(x, y), c);
        return n;
    }
};

Image test_video(int w = 640, int h = 480) {
    Image img(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) img.at(x, y) = static_cast<std::uint8_t>(60 + (x * 7 + y * 3) % 90);
    return img;
}

DisplayParams display_params(int scale = 1) {
    DisplayParams d;
    d.video_scale = scale;
    return d;
}

Compositor make_compositor(const DisplayParams& d = display_params()) {
    return Compositor(d, CameraModel{}, TargetModel{}, Font::builtin(3), Font::builtin(2));
}

AidParams only(bool AidParams::*keep) {
    AidParams p;
    p.crosshairs = p.wireframe = p.orientation_reticle = p.orientation_text = p.translation_reticle =
        p.translation_text = false;
    if (keep) p.*keep = true;
    return p;
}

Transform target_pose() {
    return make_transform(rotation_from_pitch_yaw_roll({5 * kDeg, -10 * kDeg, 4 * kDeg}), Eigen::Vector3d(10, -5, 450));
}

// A tracking frame with a pose and an error given directly (no detector needed).
AidFrame aid_with_error(double x_mm, double y_mm, double z_mm, double pitch_deg, double yaw_deg, double roll_deg,
                        AidParams params = AidParams{}) {
    AidFrame a;
    a.track.state = TrackerState::kTrack;
    a.track.found = true;
    a.track.points_valid = 0x1F;
    a.track.T_camera_target = target_pose();
    const CameraModel cam;
    const TargetModel model;
    for (int i = 0; i < kTargetPoints; ++i) {
        a.track.points_px[i] = cam.project(a.track.T_camera_target * model.points_mm[i]);
        a.track.ring_radius_px[i] = 12.0;
    }
    a.has_goal = true;
    std::snprintf(a.goal_name.data(), a.goal_name.size(), "%s", "dock");
    a.T_camera_target_goal = a.track.T_camera_target;
    a.has_error = true;
    a.error.rotation = PitchYawRoll{pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg};
    a.error.translation_mm = Eigen::Vector3d(x_mm, y_mm, z_mm);
    a.error.T_tool_goaltool = make_transform(rotation_from_pitch_yaw_roll(a.error.rotation), a.error.translation_mm);
    a.within_tolerance = false;
    a.aid = params;
    a.fps = 30.0;
    a.latency_ms = 12.5;
    return a;
}

struct Moments {
    int n = 0;
    double cx = 0, cy = 0, angle_deg = 0;
};
Moments moments_of(const GuardedScreen& s, Rgb c, Rect r) {
    Moments m;
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    r = intersect(r, Rect{0, 0, s.view.width, s.view.height});
    for (int y = r.y; y < r.bottom(); ++y)
        for (int x = r.x; x < r.right(); ++x)
            if (same(s.view.rgb_at(x, y), c)) {
                ++m.n;
                sx += x, sy += y, sxx += double(x) * x, syy += double(y) * y, sxy += double(x) * y;
            }
    if (m.n == 0) return m;
    m.cx = sx / m.n;
    m.cy = sy / m.n;
    const double mu20 = sxx / m.n - m.cx * m.cx, mu02 = syy / m.n - m.cy * m.cy, mu11 = sxy / m.n - m.cx * m.cy;
    m.angle_deg = 0.5 * std::atan2(2 * mu11, mu20 - mu02) / kDeg;
    return m;
}

Rect around(Point2 p, int half) {
    return Rect{static_cast<int>(p.x) - half, static_cast<int>(p.y) - half, 2 * half + 1, 2 * half + 1};
}

// ---------------------------------------------------------------- pixel formats

TEST(DisplayPixelFormat, NamesParseAndPackRoundTrip) {
    for (const char* name : {"rgb565", "rgb888", "bgr888", "xrgb8888", "xbgr8888"}) {
        auto f = parse_pixel_format(name);
        ASSERT_TRUE(f.ok()) << name;
        EXPECT_STREQ(pixel_format_name(*f), name);
        EXPECT_TRUE(check_pixel_format(*f).ok());
        EXPECT_TRUE(same(unpack_colour(*f, pack_colour(*f, Rgb{255, 255, 255})), Rgb{255, 255, 255})) << name;
        EXPECT_TRUE(same(unpack_colour(*f, pack_colour(*f, Rgb{0, 0, 0})), Rgb{0, 0, 0})) << name;
    }
    EXPECT_EQ(pack_colour(pixel_format_xrgb8888(), Rgb{0x12, 0x34, 0x56}), 0x123456u);
    EXPECT_EQ(pack_colour(pixel_format_xbgr8888(), Rgb{0x12, 0x34, 0x56}), 0x563412u);
    EXPECT_EQ(pack_colour(pixel_format_rgb565(), Rgb{255, 0, 0}), 0xF800u);
    const auto bad = parse_pixel_format("yuyv");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("yuyv"), std::string::npos);
    PixelFormat odd = pixel_format_rgb565();
    odd.red.length = 9;
    EXPECT_FALSE(check_pixel_format(odd).ok());
}

TEST(DisplayPixelFormat, VectorConversionMatchesTable) {
    std::vector<std::uint8_t> grey(300);
    for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = static_cast<std::uint8_t>(i * 37 + i / 256);
    for (int g = 0; g < 256; ++g) grey[g] = static_cast<std::uint8_t>(g);
    PixelFormat argb = pixel_format_xrgb8888();
    argb.transp = {24, 8};
    for (const PixelFormat f : {pixel_format_rgb565(), pixel_format_rgb888(), pixel_format_bgr888(),
                                pixel_format_xrgb8888(), pixel_format_xbgr8888(), argb}) {
        const GreyConverter conv(f);
        const int n = static_cast<int>(grey.size()) - 3;  // a tail the vector loop leaves
        std::vector<std::uint8_t> a(grey.size() * 4, 0), b(grey.size() * 4, 0);
        conv.convert(grey.data(), a.data(), n);
        conv.convert_scalar(grey.data(), b.data(), n);
        EXPECT_EQ(a, b) << pixel_format_name(f);
        for (int g = 0; g < 256; g += 51) {  // grey stays grey (565's green has one bit more)
            const Rgb c = unpack_colour(f, conv.lut(static_cast<std::uint8_t>(g)));
            EXPECT_EQ(c.r, c.b);
            EXPECT_NEAR(c.g, c.r, 4);
            EXPECT_NEAR(c.g, g, 8);
        }
        // Scaled: each grey pixel repeated, starting part-way into a repeat.
        std::vector<std::uint8_t> s(64 * 4);
        conv.convert_scaled(grey.data(), s.data(), 5, 40, 3);
        for (int j = 0; j < 40; ++j)
            EXPECT_EQ(load_pixel(s.data() + j * f.bytes_per_pixel, f.bytes_per_pixel), conv.lut(grey[(5 + j) / 3]));
    }
}

// ---------------------------------------------------------------- canvas and fonts

TEST(DisplayCanvas, ClipsEverythingIncludingAbsurdCoordinates) {
    GuardedScreen s(50, 40, pixel_format_rgb888());
    Canvas c(s.view);
    const std::uint32_t white = c.pack(Rgb{255, 255, 255});
    const double nan = std::nan("");
    c.line({-1e12, -5}, {1e12, 30}, white);
    c.line({nan, 0}, {10, 10}, white);
    c.thick_line({-100, -100}, {300, 200}, 9, white);
    c.thick_line({0, 0}, {1e300, 1e300}, 5, white);
    c.fill_rect(Rect{-10, -10, 500, 500}, white);
    const Point2 tri[3] = {{-1e9, -1e9}, {1e9, 20}, {25, 1e9}};
    c.fill_convex(tri, 3, white);
    const Point2 bad[3] = {{nan, 0}, {1, 1}, {2, 0}};
    c.fill_convex(bad, 3, white);
    TextStyle style;
    style.foreground = white;
    style.has_outline = true;
    draw_text(c, Font::builtin(4), 40, 35, "clipped", style);
    EXPECT_TRUE(s.guards_intact());
    EXPECT_EQ(s.count(Rgb{255, 255, 255}), 50 * 40);
    EXPECT_EQ(c.touched(), (Rect{0, 0, 50, 40}));
}

TEST(DisplayCanvas, FilledShapesCoverPixelCentres) {
    GuardedScreen s(40, 40, pixel_format_xrgb8888());
    Canvas c(s.view);
    const Point2 sq[4] = {{9.5, 9.5}, {19.5, 9.5}, {19.5, 14.5}, {9.5, 14.5}};
    c.fill_convex(sq, 4, c.pack(Rgb{255, 0, 0}));
    EXPECT_EQ(s.count(Rgb{255, 0, 0}), 10 * 5);
    EXPECT_EQ(s.count(Rgb{255, 0, 0}, Rect{10, 10, 10, 5}), 50);
}

TEST(DisplayFont, LoadsTheConsoleFontWithItsUnicodeTable) {
    const std::string path = "/usr/share/consolefonts/Lat15-Terminus32x16.psf.gz";
    if (::access(path.c_str(), R_OK) != 0) GTEST_SKIP() << path << " not installed (console-setup-linux)";
    auto f = Font::load_psf(path);
    ASSERT_TRUE(f.ok()) << f.message();
    EXPECT_EQ(f->width(), 16);
    EXPECT_EQ(f->height(), 32);
    auto ink = [&](char32_t cp) {
        int n = 0;
        const std::uint8_t* g = f->glyph(cp);
        for (int i = 0; i < f->bytes_per_row() * f->height(); ++i) n += __builtin_popcount(g[i]);
        return n;
    };
    EXPECT_GT(ink('A'), 20);
    EXPECT_EQ(ink(' '), 0);
    EXPECT_GT(ink(0xB0), 4);  // '°' is in Lat15
    EXPECT_NE(f->glyph(0xB0), f->glyph('?'));
    EXPECT_EQ(f->glyph(0x4E00), f->glyph('?'));      // not in the font
    EXPECT_EQ(f->text_width("Yaw \u00b0"), 5 * 16);  // UTF-8: one cell per code point
}

TEST(DisplayFont, ReadsPsf1AndReportsBadFiles) {
    // A PSF1 font of 256 8×8 glyphs without a Unicode table: glyph i is code point i.
    const std::string p1 = temp_path("font.psf");
    {
        std::vector<std::uint8_t> bytes = {0x36, 0x04, 0x00, 8};
        for (int g = 0; g < 256; ++g)
            for (int row = 0; row < 8; ++row) bytes.push_back(g == 'A' ? 0x81 : 0x00);
        std::ofstream(p1, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    }
    auto f = Font::load_psf(p1);
    ASSERT_TRUE(f.ok()) << f.message();
    EXPECT_EQ(f->width(), 8);
    EXPECT_EQ(f->height(), 8);
    EXPECT_EQ(f->glyph('A')[3], 0x81);
    EXPECT_EQ(f->glyph('B')[3], 0x00);

    const auto missing = Font::load_psf("/nonexistent/fonts/x.psf.gz");
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.message().find("/nonexistent/fonts/x.psf.gz"), std::string::npos);
    EXPECT_NE(missing.message().find("cannot open"), std::string::npos);
    const std::string junk = temp_path("junk.psf");
    std::ofstream(junk) << "definitely not a font";
    const auto bad = Font::load_psf(junk);
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("not a PSF"), std::string::npos);
    // The fallback: the built-in font, scaled.
    const Font fb = Font::load_or_builtin("/nonexistent/fonts/x.psf.gz", 4);
    EXPECT_TRUE(fb.is_builtin());
    EXPECT_EQ(fb.height(), 32);
    std::remove(p1.c_str());
    std::remove(junk.c_str());
}

// ---------------------------------------------------------------- reticle geometry from pixels

class DisplayReticle : public ::testing::Test {
protected:
    GuardedScreen screen{1280, 1024, pixel_format_xrgb8888()};
    Image video = test_video();

    // Draws only the orientation reticle; returns the moving T's moments.
    Moments moving_t(double pitch_deg, double yaw_deg, double roll_deg) {
        Compositor c = make_compositor();
        c.draw(video.view(),
               aid_with_error(0, 0, 0, pitch_deg, yaw_deg, roll_deg, only(&AidParams::orientation_reticle)),
               screen.view);
        return moments_of(screen, aid_colour::kMovingT, c.layout().aid_area);
    }
};

TEST_F(DisplayReticle, TMovesWithYawAndPitchInProportion) {
    const AidParams p;
    const Moments zero = moving_t(0, 0, 0);
    ASSERT_GT(zero.n, 1000);
    for (const double yaw : {2.0, 5.0, -9.0}) {
        const Moments m = moving_t(0, yaw, 0);
        EXPECT_NEAR(m.cx - zero.cx, yaw * p.reticle_px_per_deg, 0.6) << yaw;
        EXPECT_NEAR(m.cy - zero.cy, 0.0, 0.6);
        EXPECT_EQ(m.n, zero.n);
    }
    for (const double pitch : {3.0, -7.5}) {
        const Moments m = moving_t(pitch, 0, 0);
        EXPECT_NEAR(m.cy - zero.cy, -pitch * p.reticle_px_per_deg, 0.6) << pitch;  // pitch up: T up
        EXPECT_NEAR(m.cx - zero.cx, 0.0, 0.6);
    }
    const Moments both = moving_t(4, -6, 0);
    EXPECT_NEAR(both.cx - zero.cx, -6 * p.reticle_px_per_deg, 0.6);
    EXPECT_NEAR(both.cy - zero.cy, -4 * p.reticle_px_per_deg, 0.6);
}

TEST_F(DisplayReticle, TRotationEqualsRollError) {
    // The angle at which an ideal T about the anchor matches the drawn pixels best.
    auto best_angle = [&](const OverlayLayout& l) {
        const TShape& t = l.t_shape;
        const Point2 a = l.orientation_anchor;
        const Rect box = around(a, 90);
        std::vector<char> drawn(static_cast<std::size_t>(box.w) * box.h);
        for (int y = 0; y < box.h; ++y)
            for (int x = 0; x < box.w; ++x)
                drawn[static_cast<std::size_t>(y) * box.w + x] =
                    same(screen.view.rgb_at(box.x + x, box.y + y), aid_colour::kMovingT);
        auto misses = [&](double deg) {
            const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
            int miss = 0;
            for (int y = 0; y < box.h; ++y)
                for (int x = 0; x < box.w; ++x) {
                    const double dx = box.x + x - a.x, dy = box.y + y - a.y;
                    const double u = c * dx + s * dy, v = -s * dx + c * dy;  // un-rotate
                    const bool in = (std::abs(u) <= 0.5 * t.bar_length && std::abs(v) <= 0.5 * t.bar_thickness) ||
                                    (std::abs(u) <= 0.5 * t.stem_width && v >= -t.stem_height && v <= 0);
                    miss += in != static_cast<bool>(drawn[static_cast<std::size_t>(y) * box.w + x]);
                }
            return miss;
        };
        double best = 0;
        int best_miss = 1 << 30;
        for (double deg = -60; deg <= 60; deg += 1.0)
            if (const int m = misses(deg); m < best_miss) best_miss = m, best = deg;
        const double coarse = best;
        for (double deg = coarse - 1.0; deg <= coarse + 1.0; deg += 0.05)
            if (const int m = misses(deg); m < best_miss) best_miss = m, best = deg;
        return best;
    };
    for (const double roll : {0.0, 10.0, -25.0, 40.0}) {
        Compositor c = make_compositor();
        c.draw(video.view(), aid_with_error(0, 0, 0, 0, 0, roll, only(&AidParams::orientation_reticle)), screen.view);
        // Screen y is down, so a positive angle turns clockwise, as a positive roll does.
        EXPECT_NEAR(best_angle(c.layout()), roll, 0.5) << roll;
    }
    const Moments zero = moving_t(0, 0, 0), turned = moving_t(0, 0, 30);
    EXPECT_NEAR(turned.n, zero.n, 0.03 * zero.n);  // the same T, turned
}

TEST_F(DisplayReticle, TFillsTheHollowReferenceExactlyAtZeroError) {
    Compositor c = make_compositor();
    AidFrame a = aid_with_error(0, 0, 0, 0, 0, 0, only(&AidParams::orientation_reticle));
    a.within_tolerance = true;
    c.draw(video.view(), a, screen.view);
    const OverlayLayout& l = c.layout();
    const TShape& t = l.t_shape;
    // Filled: exactly the T's pixels, in the "within" colour.
    const int expected =
        static_cast<int>(t.bar_length * t.bar_thickness + t.stem_width * (t.stem_height - 0.5 * t.bar_thickness));
    const Rect reticle{static_cast<int>(l.orientation_anchor.x) - 60, static_cast<int>(l.orientation_anchor.y) - 70,
                       120, 90};
    const Moments m = moments_of(screen, aid_colour::kWithin, reticle);
    EXPECT_EQ(m.n, expected);
    EXPECT_NEAR(m.cx, l.orientation_anchor.x, 1e-9);
    // The reference outline is all there (no moving T pixel on it) and the gap between is black.
    const int ref = screen.count(aid_colour::kReference, reticle);
    auto grown_area = [&](double e) {  // the T grown by e: crossbar, plus the stem above it
        return (t.bar_length + 2 * e) * (t.bar_thickness + 2 * e) +
               (t.stem_width + 2 * e) * (t.stem_height - 0.5 * t.bar_thickness);
    };
    EXPECT_EQ(ref, static_cast<int>(grown_area(t.gap + t.outline) - grown_area(t.gap)));
    const Point2 a0 = l.orientation_anchor;
    const int left_edge = static_cast<int>(a0.x - 0.5 * t.bar_length + 0.5);  // first filled column
    EXPECT_TRUE(same(screen.view.rgb_at(left_edge, static_cast<int>(a0.y + 0.5)), aid_colour::kWithin));
    EXPECT_TRUE(same(screen.view.rgb_at(left_edge - 1, static_cast<int>(a0.y + 0.5)), aid_colour::kHalo));
    EXPECT_TRUE(same(screen.view.rgb_at(left_edge - 3, static_cast<int>(a0.y + 0.5)), aid_colour::kReference));
    EXPECT_TRUE(same(screen.view.rgb_at(left_edge - 4, static_cast<int>(a0.y + 0.5)), aid_colour::kReference));
}

TEST_F(DisplayReticle, TStopsAtItsEndStopAndSaysSo) {
    Compositor c = make_compositor();
    c.draw(video.view(), aid_with_error(0, 0, 0, 0, 80, 0, only(&AidParams::orientation_reticle)), screen.view);
    const Moments stopped = moments_of(screen, aid_colour::kOffScale, c.layout().aid_area);
    EXPECT_GT(stopped.n, 1000);
    EXPECT_EQ(screen.count(aid_colour::kMovingT), 0);
    EXPECT_TRUE(screen.guards_intact());
}

TEST_F(DisplayReticle, BarsFollowXAndYError) {
    const AidParams p;
    for (const auto& [x_mm, y_mm] : {std::pair{30.0, 0.0}, std::pair{-12.5, 0.0}, std::pair{0.0, 20.0},
                                     std::pair{0.0, -35.0}, std::pair{15.0, -10.0}}) {
        Compositor c = make_compositor();
        c.draw(video.view(), aid_with_error(x_mm, y_mm, 50, 0, 0, 0, only(&AidParams::translation_reticle)),
               screen.view);
        const Point2 centre = c.layout().translation_centre;
        const int cx = static_cast<int>(centre.x), cy = static_cast<int>(centre.y);
        if (x_mm != 0.0) {
            // The crosspiece: bar-coloured pixels 8..11 px above the bar's row, at its end.
            const Rect side = x_mm > 0 ? Rect{cx + 5, cy - 11, 1280, 4} : Rect{0, cy - 11, cx - 5, 4};
            const Moments piece = moments_of(screen, aid_colour::kBar, side);
            ASSERT_GT(piece.n, 0);
            EXPECT_NEAR(piece.cx - cx, x_mm * p.bar_px_per_mm, 0.6) << x_mm;
        }
        if (y_mm != 0.0) {
            const Rect side = y_mm > 0 ? Rect{cx - 11, cy + 5, 4, 1024} : Rect{cx - 11, 0, 4, cy - 5};
            const Moments piece = moments_of(screen, aid_colour::kBar, side);
            ASSERT_GT(piece.n, 0);
            EXPECT_NEAR(piece.cy - cy, y_mm * p.bar_px_per_mm, 0.6) << y_mm;
        }
        // The bar itself reaches from the centre to the crosspiece.
        if (x_mm != 0.0) {
            const int end = cx + static_cast<int>(std::lround(x_mm * p.bar_px_per_mm));
            for (int x = std::min(cx, end) + 3; x < std::max(cx, end) - 3; x += 5)
                EXPECT_TRUE(same(screen.view.rgb_at(x, cy), aid_colour::kBar)) << x;
        }
    }
}

TEST_F(DisplayReticle, ReferenceCrosshairColourFlipsWithDepthSign) {
    auto colours = [&](double z_mm) {
        Compositor c = make_compositor();
        c.draw(video.view(), aid_with_error(0, 0, z_mm, 0, 0, 0, only(&AidParams::translation_reticle)), screen.view);
        const Rect box = around(c.layout().translation_centre, 30);
        return std::array<int, 3>{screen.count(aid_colour::kDepthForward, box),
                                  screen.count(aid_colour::kDepthBack, box), screen.count(aid_colour::kWithin, box)};
    };
    const auto ahead = colours(+50), behind = colours(-50), level = colours(0.5);
    EXPECT_GT(ahead[0], 100);
    EXPECT_EQ(ahead[1], 0);
    EXPECT_GT(behind[1], 100);
    EXPECT_EQ(behind[0], 0);
    EXPECT_GT(level[2], 100);  // inside the depth tolerance: green
    EXPECT_EQ(level[0] + level[1], 0);
}

// ---------------------------------------------------------------- crosshairs, clipping, formats, toggles

TEST(DisplayCrosshairs, LandWithinOnePixelOfTheCentres) {
    for (const int scale : {1, 2, 3}) {
        DisplayParams d = display_params(scale);
        d.video_x = 17;
        d.video_y = 9;
        Compositor c = make_compositor(d);
        GuardedScreen s(2200, 1600, pixel_format_xbgr8888());
        const Image video = test_video();
        AidFrame a = aid_with_error(0, 0, 0, 0, 0, 0, only(&AidParams::crosshairs));
        a.track.points_px = {Eigen::Vector2d(100.3, 80.7), Eigen::Vector2d(520.5, 90.2), Eigen::Vector2d(510.8, 400.4),
                             Eigen::Vector2d(120.1, 390.9), Eigen::Vector2d(310.6, 85.5)};
        c.draw(video.view(), a, s.view);
        for (int i = 0; i < kTargetPoints; ++i) {
            const Point2 want = screen_from_camera(c.layout(), a.track.points_px[i]);
            const Rect box = around(want, 70);
            // The crosshair's row is the one with most of its pixels, its column likewise.
            int best_row = -1, best_col = -1, row_n = 0, col_n = 0;
            for (int y = box.y; y < box.bottom(); ++y)
                if (const int n = s.count(aid_colour::kCrosshair[i], Rect{box.x, y, box.w, 1}); n > row_n)
                    row_n = n, best_row = y;
            for (int x = box.x; x < box.right(); ++x)
                if (const int n = s.count(aid_colour::kCrosshair[i], Rect{x, box.y, 1, box.h}); n > col_n)
                    col_n = n, best_col = x;
            ASSERT_GT(row_n, 10) << "P" << i + 1 << " scale " << scale;
            EXPECT_LE(std::abs(best_col - want.x), 1.0) << "P" << i + 1 << " scale " << scale;
            EXPECT_LE(std::abs(best_row - want.y), 1.0) << "P" << i + 1 << " scale " << scale;
        }
    }
}

TEST(DisplayClipping, NothingIsDrawnOutsideTheScreen) {
    const Image video = test_video();
    for (const PixelFormat f : {pixel_format_rgb565(), pixel_format_rgb888(), pixel_format_xrgb8888()}) {
        for (const auto& [w, h, scale] : {std::tuple{200, 150, 2}, std::tuple{640, 480, 1}, std::tuple{1281, 777, 3}}) {
            GuardedScreen s(w, h, f);
            Compositor c = make_compositor(display_params(scale));
            AidFrame a = aid_with_error(1e4, -1e4, -1e4, 170, -170, 179);
            a.track.points_px = {Eigen::Vector2d(-1e9, 0), Eigen::Vector2d(1e9, 1e9), Eigen::Vector2d(std::nan(""), 3),
                                 Eigen::Vector2d(639.9, 479.9), Eigen::Vector2d(0, 0)};
            a.T_camera_target_goal = make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -100));
            a.within_tolerance = true;
            a.threshold_offset = 5;  // the contrast sign
            a.now_ns = 1000;
            c.draw(video.view(), a, s.view);
            a.threshold_offset = 7;
            c.draw(video.view(), a, s.view);
            EXPECT_TRUE(s.guards_intact()) << pixel_format_name(f) << " " << w << "x" << h;
        }
    }
}

TEST(DisplayFormats, EveryPixelFormatGivesTheSamePicture) {
    const Image video = test_video();
    const AidFrame a = aid_with_error(22, -14, 30, 3, -5, 8);
    GuardedScreen ref(1024, 768, pixel_format_xrgb8888());
    make_compositor().draw(video.view(), a, ref.view);
    for (const PixelFormat f : {pixel_format_rgb565(), pixel_format_rgb888(), pixel_format_bgr888(),
                                pixel_format_xbgr8888(), pixel_format_xrgb8888()}) {
        GuardedScreen s(1024, 768, f);
        make_compositor().draw(video.view(), a, s.view);
        int differ = 0;
        for (int y = 0; y < 768; ++y)
            for (int x = 0; x < 1024; ++x) {
                const Rgb want = unpack_colour(f, pack_colour(f, ref.view.rgb_at(x, y)));  // at this format's depth
                differ += !same(s.view.rgb_at(x, y), want);
            }
        EXPECT_EQ(differ, 0) << pixel_format_name(f);
        EXPECT_TRUE(s.guards_intact());
    }
}

TEST(DisplayToggles, EachElementSwitchesOff) {
    const Image video = test_video();
    GuardedScreen none(1280, 1024, pixel_format_xrgb8888());
    Compositor c0 = make_compositor();
    c0.draw(video.view(), aid_with_error(22, -14, 30, 3, -5, 8, only(nullptr)), none.view);
    const OverlayLayout l = c0.layout();
    // Everything off: the video exactly as captured, nothing over it or beside it.
    for (int y = l.video.y; y < l.video.bottom(); y += 3)
        for (int x = l.video.x; x < l.video.right(); x += 3) {
            const std::uint8_t g = video.at(x - l.video.x, y - l.video.y);
            ASSERT_TRUE(same(none.view.rgb_at(x, y), Rgb{g, g, g})) << x << "," << y;
        }
    EXPECT_EQ(none.count(aid_colour::kBackground, l.aid_area), l.aid_area.w * l.aid_area.h - l.video.w * l.video.h);
    auto differing = [&](const GuardedScreen& s, Rect r) {
        int n = 0;
        for (int y = r.y; y < r.bottom(); ++y)
            for (int x = r.x; x < r.right(); ++x) n += !same(s.view.rgb_at(x, y), none.view.rgb_at(x, y));
        return n;
    };
    for (bool AidParams::*e :
         {&AidParams::crosshairs, &AidParams::wireframe, &AidParams::orientation_reticle, &AidParams::orientation_text,
          &AidParams::translation_reticle, &AidParams::translation_text}) {
        GuardedScreen s(1280, 1024, pixel_format_xrgb8888());
        Compositor c = make_compositor();
        c.draw(video.view(), aid_with_error(22, -14, 30, 3, -5, 8, only(e)), s.view);
        const bool text = e == &AidParams::orientation_text || e == &AidParams::translation_text;
        EXPECT_GT(differing(s, text ? l.text : l.aid_area), 50);
        EXPECT_EQ(differing(s, text ? l.aid_area : l.text), 0);
    }
}

TEST(DisplayCompositor, NotTrackingPassesTheVideoThroughAndLostStillShowsIt) {
    const Image video = test_video();
    GuardedScreen s(1280, 1024, pixel_format_xrgb8888());
    Compositor c = make_compositor();
    AidFrame a = aid_with_error(22, -14, 30, 3, -5, 8);
    a.track.state = TrackerState::kNotTracking;
    c.draw(video.view(), a, s.view);
    const Rect v = c.layout().video;
    int video_pixels = 0;
    for (int y = v.y; y < v.bottom(); ++y)
        for (int x = v.x; x < v.right(); ++x) {
            const std::uint8_t g = video.at(x - v.x, y - v.y);
            video_pixels += same(s.view.rgb_at(x, y), Rgb{g, g, g});
        }
    EXPECT_EQ(video_pixels, v.w * v.h);

    // Lost: the video is there apart from the sign; the alarm colour says it.
    GuardedScreen lost(1280, 1024, pixel_format_xrgb8888());
    Compositor c2 = make_compositor();
    AidFrame l = aid_with_error(0, 0, 0, 0, 0, 0);
    l.track.state = TrackerState::kAcquire;
    l.track.found = false;
    l.has_error = false;
    l.track.lost_since_ns = 1'000'000'000;
    l.now_ns = 3'500'000'000;
    c2.draw(video.view(), l, lost.view);
    int same_video = 0;
    for (int y = v.y; y < v.bottom(); ++y)
        for (int x = v.x; x < v.right(); ++x) {
            const std::uint8_t g = video.at(x - v.x, y - v.y);
            same_video += same(lost.view.rgb_at(x, y), Rgb{g, g, g});
        }
    EXPECT_GT(same_video, 0.85 * v.w * v.h);
    EXPECT_GT(lost.count(aid_colour::kAlarm, c2.layout().aid_area), 500);
    EXPECT_GT(lost.count(aid_colour::kAlarm, c2.layout().text), 50);
}

TEST(DisplayCompositor, UnchangedTextIsNotRedrawnAndOverlayTrailsAreErased) {
    const Image video = test_video();
    GuardedScreen s(1280, 1024, pixel_format_xrgb8888());
    Compositor c = make_compositor();
    AidFrame a = aid_with_error(22, -14, 30, 3, -5, 8);
    const RowSpan first = c.draw(video.view(), a, s.view);
    EXPECT_EQ(first.begin, 0);
    EXPECT_EQ(first.end, 1024);
    const RowSpan second = c.draw(video.view(), a, s.view);
    EXPECT_LE(second.end, c.layout().text.y);  // the text region is left alone
    // The T moves: its old pixels beside the video are erased, the new ones drawn.
    GuardedScreen fresh(1280, 1024, pixel_format_xrgb8888());
    AidFrame moved = aid_with_error(22, -14, 30, -6, 9, -20);
    c.draw(video.view(), moved, s.view);
    make_compositor().draw(video.view(), moved, fresh.view);
    EXPECT_EQ(s.bytes, fresh.bytes);
}

TEST(DisplayCompositor, ComposeAllocatesNothingInSteadyState) {
    const Image video = test_video();
    FileFramebufferParams p;
    p.path = temp_path("alloc.raw");
    p.width = 1280;
    p.height = 1024;
    p.format = pixel_format_xrgb8888();
    auto fb = FileFramebuffer::open(p);
    ASSERT_TRUE(fb.ok()) << fb.message();
    Compositor c = make_compositor();
    AidFrame a = aid_with_error(22, -14, 30, 3, -5, 8);
    a.track.lost_since_ns = 0;
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(c.compose(video.view(), a, **fb).ok());
    testing::AllocationCounter counter;
    for (int i = 0; i < 10; ++i) {
        a.fps = 29.0 + 0.1 * i;
        a.error.rotation.yaw = 0.01 * i;
        auto t = c.compose(video.view(), a, **fb);
        ASSERT_TRUE(t.ok());
        EXPECT_LE(t->start_ns, t->end_ns);
        EXPECT_LE(t->end_ns, t->shown_ns);
    }
    EXPECT_EQ(counter.count(), 0);
    std::remove(p.path.c_str());
}

// ---------------------------------------------------------------- framebuffers, snapshots, recordings

TEST(DisplayFileFramebuffer, RoundTripsThroughTheFileWithPaddedLines) {
    const Image video = test_video();
    FileFramebufferParams p;
    p.path = temp_path("fb.raw");
    p.width = 800;
    p.height = 600;
    p.format = pixel_format_rgb565();
    p.line_length = 800 * 2 + 64;
    RgbImage shown;
    std::size_t shown_offset = 0;
    {
        auto fb = FileFramebuffer::open(p);
        ASSERT_TRUE(fb.ok()) << fb.message();
        EXPECT_EQ((*fb)->size_bytes(), static_cast<std::size_t>(p.line_length) * 600 * 2);
        for (int b = 0; b < 2; ++b)
            for (int y = 0; y < 600; ++y) std::memset((*fb)->buffer(b).row(y) + 1600, 0xA5, 64);
        Compositor c = make_compositor();
        ASSERT_TRUE(c.compose(video.view(), aid_with_error(10, 5, 20, 1, 2, 3), **fb).ok());
        EXPECT_EQ((*fb)->back_index(), 1);
        ASSERT_TRUE(c.compose(video.view(), aid_with_error(-10, 5, 20, 1, -2, 3), **fb).ok());
        EXPECT_EQ((*fb)->back_index(), 0);
        EXPECT_EQ((*fb)->presents(), 2u);
        for (int b = 0; b < 2; ++b)
            for (int y = 0; y < 600; ++y)
                for (int i = 1600; i < p.line_length; ++i) ASSERT_EQ((*fb)->buffer(b).row(y)[i], 0xA5);
        read_screen((*fb)->shown_buffer(), shown);
        shown_offset = static_cast<std::size_t>(p.line_length) * 600;  // the second half is on screen
    }
    std::ifstream in(p.path, std::ios::binary);
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_EQ(bytes.size(), static_cast<std::size_t>(p.line_length) * 600 * 2 + FileFramebuffer::kTrailerBytes);
    const PixelView file_view{bytes.data() + shown_offset, 800, 600, p.line_length, p.format};
    RgbImage from_file;
    read_screen(file_view, from_file);
    EXPECT_EQ(from_file.rgb, shown.rgb);
    // Reopened, the file keeps its pictures.
    auto again = FileFramebuffer::open(p);
    ASSERT_TRUE(again.ok());
    RgbImage reopened;
    read_screen((*again)->buffer(1), reopened);
    EXPECT_EQ(reopened.rgb, shown.rgb);
    std::remove(p.path.c_str());
}

// Issue 16, item 3: a file that is not ours, a symlink or a FIFO is refused and left as it was.
TEST(DisplayFileFramebuffer, RefusesToOverwriteWhatIsNotOurs) {
    FileFramebufferParams p;
    p.width = 64;
    p.height = 48;
    p.format = pixel_format_xrgb8888();
    p.path = temp_path("notes.txt");
    { std::ofstream(p.path) << "someone else's file\n"; }
    auto r = FileFramebuffer::open(p);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("not a teleaid framebuffer file"), std::string::npos) << r.message();
    std::ifstream in(p.path);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "someone else's file\n");

    const std::string link = temp_path("link.raw");
    std::remove(link.c_str());
    ASSERT_EQ(::symlink(p.path.c_str(), link.c_str()), 0);
    FileFramebufferParams l = p;
    l.path = link;
    r = FileFramebuffer::open(l);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("symbolic link"), std::string::npos) << r.message();

    FileFramebufferParams f = p;
    f.path = temp_path("fb.fifo");
    std::remove(f.path.c_str());
    ASSERT_EQ(::mkfifo(f.path.c_str(), 0600), 0);
    r = FileFramebuffer::open(f);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("not a regular file"), std::string::npos) << r.message();

    // Ours (it ends with the trailer): reopened with another geometry, it is taken.
    FileFramebufferParams o = p;
    o.path = temp_path("ours.raw");
    std::remove(o.path.c_str());
    ASSERT_TRUE(FileFramebuffer::open(o).ok());
    o.width = 32;
    auto again = FileFramebuffer::open(o);
    ASSERT_TRUE(again.ok()) << again.message();
    EXPECT_EQ(std::filesystem::file_size(o.path), (*again)->file_bytes());
    for (const std::string& q : {p.path, link, f.path, o.path}) std::remove(q.c_str());
}

// Item 3: the file cut short by another process is no SIGBUS: the next present writes it whole.
TEST(DisplayFileFramebuffer, SurvivesTruncationByAnotherProcess) {
    FileFramebufferParams p;
    p.path = temp_path("cut.raw");
    std::remove(p.path.c_str());
    p.width = 320;
    p.height = 240;
    p.format = pixel_format_xrgb8888();
    auto fb = FileFramebuffer::open(p);
    ASSERT_TRUE(fb.ok()) << fb.message();
    const std::size_t bytes = (*fb)->file_bytes();
    ASSERT_EQ(std::filesystem::file_size(p.path), bytes);
    std::memset((*fb)->back_buffer().row(0), 0x5A, static_cast<std::size_t>((*fb)->line_length()) * 240);
    ASSERT_EQ(::truncate(p.path.c_str(), 100), 0);
    ASSERT_TRUE((*fb)->present({0, 10}).ok());
    EXPECT_EQ((*fb)->repairs(), 1u);
    ASSERT_EQ(std::filesystem::file_size(p.path), bytes);
    std::ifstream in(p.path, std::ios::binary);
    std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // Every row of the picture, not only the 10 said to have changed.
    EXPECT_EQ(file[static_cast<std::size_t>((*fb)->line_length()) * 200], 0x5A);
    // The trailer marks it as ours again.
    const int fd = ::open(p.path.c_str(), O_RDONLY);
    ASSERT_GE(fd, 0);
    EXPECT_TRUE(FileFramebuffer::is_ours(fd, bytes));
    ::close(fd);
    // Cut to nothing while drawing: drawing goes to memory, present writes the file again.
    ASSERT_EQ(::truncate(p.path.c_str(), 0), 0);
    std::memset((*fb)->back_buffer().row(0), 0x11, 16);
    ASSERT_TRUE((*fb)->present().ok());
    EXPECT_EQ((*fb)->repairs(), 2u);
    EXPECT_EQ(std::filesystem::file_size(p.path), bytes);
    std::remove(p.path.c_str());
}

TEST(DisplayFileFramebuffer, ErrorsNameTheFile) {
    FileFramebufferParams p;
    p.path = "/nonexistent-dir/fb.raw";
    p.format = pixel_format_xrgb8888();
    const auto r = FileFramebuffer::open(p);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("/nonexistent-dir/fb.raw"), std::string::npos);
    EXPECT_NE(r.message().find("No such file"), std::string::npos);
    p.path = temp_path("short.raw");
    p.line_length = 100;
    EXPECT_FALSE(FileFramebuffer::open(p).ok());

    DisplayParams d;
    d.kind = DisplayParams::Kind::file;
    d.file = temp_path("made.raw");
    d.file_width = 320;
    d.file_height = 200;
    d.file_format = "bgr888";
    d.double_buffer = false;
    auto made = make_framebuffer(d);
    ASSERT_TRUE(made.ok()) << made.message();
    EXPECT_EQ((*made)->buffer_count(), 1);
    EXPECT_EQ((*made)->format(), pixel_format_bgr888());
    d.file_format = "nv12";
    const auto bad = make_framebuffer(d);
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("nv12"), std::string::npos);
    std::remove(temp_path("made.raw").c_str());
}

TEST(DisplayFbdev, MissingDeviceIsAClearError) {
    const auto r = FbdevFramebuffer::open("/dev/fb-teleaid-missing");
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("/dev/fb-teleaid-missing"), std::string::npos);
    EXPECT_NE(r.message().find("No such file"), std::string::npos);
    DisplayParams d;
    d.kind = DisplayParams::Kind::fbdev;
    d.device = "/dev/fb-teleaid-missing";
    EXPECT_FALSE(make_framebuffer(d).ok());
}

TEST(DisplayFbdev, ComposesOnARealFramebufferAndRestoresIt) {
    const char* device = "/dev/fb0";
    if (::access(device, R_OK | W_OK) != 0) GTEST_SKIP() << device << " absent or not writable";
    std::vector<std::uint8_t> before;
    {
        auto fb = FbdevFramebuffer::open(device);
        ASSERT_TRUE(fb.ok()) << fb.message();
        Compositor c = make_compositor();
        const Image video = test_video();
        for (int i = 0; i < 3; ++i) ASSERT_TRUE(c.compose(video.view(), aid_with_error(10, 5, 20, 1, 2, 3), **fb).ok());
        RgbImage shown;
        read_screen((*fb)->shown_buffer(), shown);
        const OverlayLayout& l = c.layout();
        const Rect v = intersect(l.video, l.aid_area);
        if (!v.empty()) {
            const int x = v.x + v.w / 2 + 7, y = v.y + 3;  // a video pixel clear of the aid
            const std::uint8_t g = video.at(x - l.video.x, y - l.video.y);
            const Rgb want = unpack_colour((*fb)->format(), pack_colour((*fb)->format(), Rgb{g, g, g}));
            EXPECT_EQ(shown.at(x, y)[0], want.r);
        }
    }
    auto again = FbdevFramebuffer::open(device);
    EXPECT_TRUE(again.ok());
}

TEST(DisplayRecorder, PngAndY4mOfTheComposedScreen) {
    GuardedScreen s(66, 50, pixel_format_rgb565());
    Canvas c(s.view);
    c.fill_rect(Rect{0, 0, 66, 50}, c.pack(Rgb{255, 255, 255}));
    c.fill_rect(Rect{0, 0, 32, 50}, c.pack(Rgb{0, 0, 0}));
    c.fill_rect(Rect{32, 0, 2, 50}, c.pack(Rgb{255, 0, 0}));
    const std::string png = temp_path("screen.png");
    ASSERT_TRUE(write_screen_png(png, s.view).ok());
    std::ifstream in(png, std::ios::binary);
    char sig[8] = {};
    in.read(sig, 8);
    EXPECT_EQ(std::memcmp(sig, "\x89PNG\r\n\x1a\n", 8), 0);

    const std::string y4m = temp_path("screen.y4m");
    {
        auto rec = ScreenRecorder::create_y4m(y4m, 66, 50, 30, 1);
        ASSERT_TRUE(rec.ok()) << rec.message();
        ASSERT_TRUE((*rec)->write(s.view).ok());
        ASSERT_TRUE((*rec)->write(s.view).ok());
        GuardedScreen wrong(10, 10, pixel_format_rgb565());
        EXPECT_FALSE((*rec)->write(wrong.view).ok());
        ASSERT_TRUE((*rec)->close().ok());
        EXPECT_EQ((*rec)->frames(), 2);
    }
    auto reader = Y4mReader::open(y4m);
    ASSERT_TRUE(reader.ok()) << reader.message();
    EXPECT_EQ((*reader)->header().width, 66);
    EXPECT_EQ((*reader)->header().chroma_bytes, 2u * 33 * 25);
    Image luma(66, 50);
    for (int f = 0; f < 2; ++f) {
        auto got = (*reader)->read_frame(luma.mutable_view());
        ASSERT_TRUE(got.ok() && *got);
        EXPECT_EQ(luma.at(5, 5), 0);
        EXPECT_EQ(luma.at(60, 40), 255);
        EXPECT_NEAR(luma.at(32, 10), 76, 1);  // red: 0.299 · 255
    }
    auto end = (*reader)->read_frame(luma.mutable_view());
    EXPECT_TRUE(end.ok() && !*end);
    std::remove(png.c_str());
    std::remove(y4m.c_str());
}

TEST(DisplayConfig, DisplayAndAidSectionsParse) {
    auto c = parse_config(
        "[display]\nkind = \"file\"\nfile_format = \"rgb565\"\nfile_line_length = 4096\nvideo_scale = 2\n"
        "double_buffer = false\nlabel_font = \"x.psf\"\n[aid]\nreticle_max_px = 80\nwireframe = false\n",
        "t.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->display.file_format, "rgb565");
    EXPECT_EQ(c->display.file_line_length, 4096);
    EXPECT_FALSE(c->display.double_buffer);
    EXPECT_EQ(c->display.label_font, "x.psf");
    EXPECT_EQ(c->aid.reticle_max_px, 80.0);
    EXPECT_FALSE(c->aid.wireframe);
    const auto bad = parse_config("[display]\nfile_format = \"rgb555\"\n", "t.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("t.toml:2"), std::string::npos);
    EXPECT_NE(bad.message().find("display.file_format"), std::string::npos);
    const auto short_line = parse_config("[display]\nfile_width = 100\nfile_line_length = 200\n", "t.toml");
    ASSERT_FALSE(short_line.ok());
    EXPECT_NE(short_line.message().find("file_line_length"), std::string::npos);
}

}  // namespace
}  // namespace teleaid
