// Unit tests of the pure vision stages: histogram / threshold, connected components, ellipse and
// concentric-conic fitting, planar pose, bilinear sampling. Expected values come from first
// principles (analytic shapes, brute-force per-pixel computations, exact projections through the
// docs/DESIGN.md "Lens"), not from the code's own output.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/ccc.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/ellipse_fit.hpp"
#include "teleaid/vision/planar_pose.hpp"
#include "teleaid/vision/threshold.hpp"

namespace teleaid {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

std::uint8_t clamp_u8(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

// A buffer with stride > width whose padding holds `garbage`.
struct PaddedImage {
    int width, height, stride;
    std::vector<std::uint8_t> buf;
    PaddedImage(int w, int h, int pad, std::uint8_t garbage)
        : width(w), height(h), stride(w + pad), buf(static_cast<std::size_t>(stride) * h, garbage) {}
    std::uint8_t& at(int x, int y) { return buf[static_cast<std::size_t>(y) * stride + x]; }
    ImageView view() const { return ImageView{buf.data(), width, height, stride}; }
};

// ---------------------------------------------------------------------------------------------
// Histogram and Otsu

TEST(Otsu, TwoLevelHistogramSplitsMidway) {
    Histogram h;
    h.bins[50] = 1000;
    h.bins[200] = 3000;
    h.total = 4000;
    const int t = otsu_threshold(h);
    // Pixels < t are dark: 50 dark, 200 bright, and the cut centred in the empty gap.
    EXPECT_GT(t, 50);
    EXPECT_LE(t, 200);
    EXPECT_NEAR(t, 125.0, 1.0);
}

TEST(Otsu, AdjacentLevelsStillSplit) {
    Histogram h;
    h.bins[99] = 500;
    h.bins[100] = 700;
    h.total = 1200;
    EXPECT_EQ(otsu_threshold(h), 100);  // the only threshold separating them: 99 < t ≤ 100
}

TEST(Otsu, BimodalGaussianMixtureLiesBetweenMeans) {
    std::mt19937 rng(31);
    struct Case {
        double m0, s0, m1, s1, w0;
    };
    for (const Case& c : {Case{60, 12, 180, 12, 0.5}, Case{40, 8, 150, 15, 0.3}, Case{90, 10, 210, 6, 0.7}}) {
        std::normal_distribution<double> a(c.m0, c.s0), b(c.m1, c.s1);
        std::bernoulli_distribution pick(c.w0);
        Histogram h;
        for (int i = 0; i < 200000; ++i) ++h.bins[clamp_u8(pick(rng) ? a(rng) : b(rng))];
        h.total = 200000;
        const int t = otsu_threshold(h);
        EXPECT_GT(t, c.m0 + 2.0 * c.s0) << c.m0 << " / " << c.m1;
        EXPECT_LT(t, c.m1 - 2.0 * c.s1) << c.m0 << " / " << c.m1;
        if (c.w0 == 0.5 && c.s0 == c.s1) {
            EXPECT_NEAR(t, 0.5 * (c.m0 + c.m1), 4.0);  // symmetric mixture
        }
    }
}

TEST(Otsu, EmptyHistogramIsZero) {
    Histogram h;
    EXPECT_EQ(otsu_threshold(h), 0);
}

TEST(Otsu, SingleLevelHistogramIsZero) {
    // Regression (was a bug, fixed in d6160d5): the cut used to be "centred" in the empty bins
    // below the only level, returning (0 + 100 + 1) / 2 = 50 instead of the documented 0.
    for (int level : {0, 1, 100, 255}) {
        Histogram h;
        h.bins[level] = 5000;
        h.total = 5000;
        EXPECT_EQ(otsu_threshold(h), 0) << "level " << level;
    }
}

TEST(Histogram, HonoursStride) {
    PaddedImage img(37, 23, 27, 255);  // padding full of 255, which the image itself never has
    std::mt19937 rng(32);
    std::uniform_int_distribution<int> v(0, 100);
    std::array<std::uint32_t, 256> expected{};
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) ++expected[img.at(x, y) = static_cast<std::uint8_t>(v(rng))];
    Histogram h;
    h.bins[7] = 12345;  // stale content must be cleared
    compute_histogram(img.view(), h);
    EXPECT_EQ(h.total, 37u * 23u);
    for (int i = 0; i < 256; ++i) EXPECT_EQ(h.bins[i], expected[i]) << "bin " << i;
    EXPECT_EQ(h.bins[255], 0u);
}

// ---------------------------------------------------------------------------------------------
// Noise estimate

TEST(NoiseSigma, FlatImageWithGaussianNoise) {
    for (double sigma : {3.0, 1.5, 6.0}) {
        Image img(640, 480);
        std::mt19937 rng(33);
        std::normal_distribution<double> n(128.0, sigma);
        for (int y = 0; y < 480; ++y)
            for (int x = 0; x < 640; ++x) img.at(x, y) = clamp_u8(n(rng));
        // Rounding adds uniform quantisation noise of variance 1/12.
        const double expected = std::sqrt(sigma * sigma + 1.0 / 12.0);
        EXPECT_NEAR(estimate_noise_sigma(img.view()), expected, 0.15 * expected) << "sigma " << sigma;
    }
}

TEST(NoiseSigma, CleanImageWithStepEdgesIsNearZero) {
    Image img(640, 480, 40);
    for (int y = 0; y < 480; ++y)
        for (int x = 0; x < 640; ++x) {
            if (x > 200) img.at(x, y) = 220;
            if (x > 400 && y > 100 && y < 300) img.at(x, y) = 90;
            if ((x / 50 + y / 50) % 7 == 0) img.at(x, y) = 160;
        }
    const double s = estimate_noise_sigma(img.view());
    // Exact 0 is not reachable: the median is interpolated inside the zero bin, so a perfectly
    // clean image reads at most 0.5 / (0.6745 √6) ≈ 0.3 — a tenth of the noise measured above.
    EXPECT_LT(s, 0.31);
    EXPECT_GE(s, 0.0);
}

TEST(NoiseSigma, HonoursStride) {
    PaddedImage img(300, 200, 20, 0);
    std::mt19937 rng(34);
    std::normal_distribution<double> n(128.0, 3.0);
    std::uniform_int_distribution<int> g(0, 255);
    for (int y = 0; y < 200; ++y) {
        for (int x = 0; x < 300; ++x) img.at(x, y) = clamp_u8(n(rng));
        for (int x = 300; x < 320; ++x) img.at(x, y) = static_cast<std::uint8_t>(g(rng));  // wild garbage
    }
    const double expected = std::sqrt(9.0 + 1.0 / 12.0);
    EXPECT_NEAR(estimate_noise_sigma(img.view()), expected, 0.15 * expected);
}

// ---------------------------------------------------------------------------------------------
// Adaptive threshold

struct Disk {
    double cx, cy, r;
};

TEST(AdaptiveThreshold, DarkDisksUnderStrongIlluminationGradient) {
    // Reflectance 0.9 (card) and 0.25 (ink) under light rising 5× from left to right: a dark disk on
    // the right (≈ 64) is brighter than the card on the left (≈ 46), so no global threshold works.
    const int W = 640, H = 480;
    std::vector<Disk> disks;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 5; ++i) disks.push_back({64.0 + 128.0 * i + 0.37, 60.0 + 120.0 * j + 0.21, 22.0});
    auto light = [&](double x) { return 0.2 + 0.8 * x / (W - 1); };
    Image img(W, H);
    std::mt19937 rng(35);
    std::normal_distribution<double> noise(0.0, 1.0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double refl = 0.9;
            for (const Disk& d : disks)
                if (std::hypot(x - d.cx, y - d.cy) < d.r) refl = 0.25;
            img.at(x, y) = clamp_u8(255.0 * refl * light(x) + noise(rng));
        }
    // No single threshold separates all ink from all card here.
    int ink_max = 0, card_min = 255;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            bool in = false;
            for (const Disk& d : disks) in |= std::hypot(x - d.cx, y - d.cy) < d.r;
            if (in)
                ink_max = std::max<int>(ink_max, img.at(x, y));
            else
                card_min = std::min<int>(card_min, img.at(x, y));
        }
    ASSERT_GT(ink_max, card_min);

    ThresholdParams params;
    AdaptiveThreshold at;
    at.configure(W, H, params);
    const TileThresholds th = at.compute(img.view());
    ASSERT_EQ(th.tile_px, params.tile_px);
    ASSERT_EQ(th.tiles_x, W / params.tile_px);
    ASSERT_EQ(th.tiles_y, H / params.tile_px);
    int checked_in = 0, checked_out = 0, wrong_in = 0, wrong_out = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double nearest = 1e9;  // signed distance to the nearest disk edge (< 0 inside)
            for (const Disk& d : disks) nearest = std::min(nearest, std::hypot(x - d.cx, y - d.cy) - d.r);
            const int tx = x / th.tile_px, ty = y / th.tile_px;
            const int v = img.at(x, y);
            EXPECT_LE(th.low(tx, ty), th.high(tx, ty));
            if (nearest < -6.0) {
                ++checked_in;
                if (!(v < th.low(tx, ty))) ++wrong_in;
            } else if (nearest > 6.0 && nearest < 30.0) {
                ++checked_out;
                if (!(v >= th.high(tx, ty))) ++wrong_out;
            }
        }
    EXPECT_GT(checked_in, 5000);
    EXPECT_GT(checked_out, 50000);
    EXPECT_EQ(wrong_in, 0);
    EXPECT_EQ(wrong_out, 0);
}

TEST(AdaptiveThreshold, SmoothGradientAloneIsNotStructure) {
    // Regression for a bug this test found (fixed in the working tree by the fine-edge check of
    // threshold_level): one dark disk in the middle of a white card lit 0.6 → 1.0 from left to
    // right (a 40 % falloff, ordinary vignetting). Far from the disk no 3×3-tile window at level 0
    // has contrast, and the level fallback took the mid-range of a coarse level (8× tiles, a 192 px
    // window) whose max − min was only the gradient (+ noise) yet exceeded min_contrast 24. That mid
    // cut through the smooth card: 47 434 card pixels ended below `low` and, through the row
    // hysteresis, 155 992 px (half the image) were labelled as false dark components. A coarse
    // level may only lend its threshold where its window also holds a fine-level edge.
    const int W = 640, H = 480;
    const Disk disk{320.4, 240.3, 22.0};
    Image img(W, H);
    std::mt19937 rng(36);
    std::normal_distribution<double> noise(0.0, 1.0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double refl = std::hypot(x - disk.cx, y - disk.cy) < disk.r ? 0.25 : 0.9;
            img.at(x, y) = clamp_u8(255.0 * refl * (0.6 + 0.4 * x / (W - 1)) + noise(rng));
        }
    AdaptiveThreshold at;
    at.configure(W, H, ThresholdParams{});
    const TileThresholds th = at.compute(img.view());
    int far = 0, far_dark = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            if (std::hypot(x - disk.cx, y - disk.cy) - disk.r < 30.0) continue;
            ++far;
            far_dark += img.at(x, y) < th.low(x / th.tile_px, y / th.tile_px);
        }
    ASSERT_GT(far, 250000);
    EXPECT_EQ(far_dark, 0) << "of " << far << " card pixels far from the disk";
    // Consequence downstream: the only dark component should be the disk.
    ConnectedComponents cc;
    cc.configure(W, H);
    cc.label(img.view(), th);
    std::int64_t dark_area = 0;
    for (const Component& c : cc.components())
        if (c.dark) dark_area += c.area;
    EXPECT_NEAR(double(dark_area), kPi * disk.r * disk.r, 2.0 * kPi * disk.r);
}

TEST(AdaptiveThreshold, LargeUniformDarkSquareUsesCoarserLevel) {
    // 60×60 px of black (larger than the 3×3-tile window of 24 px at tile 8) on white: its inner
    // tiles see no contrast at level 0 and must take the threshold of a coarser level.
    const int W = 320, H = 240, X0 = 131, Y0 = 77, S = 60;
    Image img(W, H, 230);
    for (int y = Y0; y < Y0 + S; ++y)
        for (int x = X0; x < X0 + S; ++x) img.at(x, y) = 20;
    AdaptiveThreshold at;
    at.configure(W, H, ThresholdParams{});
    const TileThresholds th = at.compute(img.view());
    int dark_inside = 0, bright_near = 0, near_total = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int tx = x / th.tile_px, ty = y / th.tile_px;
            const bool inside = x >= X0 && x < X0 + S && y >= Y0 && y < Y0 + S;
            if (inside) {
                dark_inside += img.at(x, y) < th.low(tx, ty);
            } else if (x >= X0 - 20 && x < X0 + S + 20 && y >= Y0 - 20 && y < Y0 + S + 20) {
                ++near_total;
                bright_near += img.at(x, y) >= th.high(tx, ty);
            }
        }
    EXPECT_EQ(dark_inside, S * S);
    EXPECT_EQ(bright_near, near_total);
    // The centre tile's threshold lies between the two levels.
    const int ctx = (X0 + S / 2) / th.tile_px, cty = (Y0 + S / 2) / th.tile_px;
    EXPECT_GT(th.low(ctx, cty), 20);
    EXPECT_LT(th.high(ctx, cty), 230);
}

TEST(AdaptiveThreshold, UniformImageHasNoContrastAnywhere) {
    Image img(200, 120, 140);
    AdaptiveThreshold at;
    at.configure(200, 120, ThresholdParams{});
    const TileThresholds th = at.compute(img.view());
    for (int ty = 0; ty < th.tiles_y; ++ty)
        for (int tx = 0; tx < th.tiles_x; ++tx) {
            EXPECT_EQ(th.low(tx, ty), 0);  // both 0: no contrast, all bright
            EXPECT_EQ(th.high(tx, ty), 0);
        }
}

// ---------------------------------------------------------------------------------------------
// Runs

// Checks the runs of one row against the rule in connected_components.hpp: the runs tile
// [0, width), alternate, each switch happens at the first pixel that satisfies the switching
// condition, and no pixel inside a run satisfies it.
void check_runs_rule(const std::vector<std::uint8_t>& row, const std::vector<std::uint8_t>& lo,
                     const std::vector<std::uint8_t>& hi, const std::vector<teleaid::Run>& runs, int y) {
    const int width = static_cast<int>(row.size());
    ASSERT_FALSE(runs.empty());
    EXPECT_EQ(runs.front().x0, 0);
    EXPECT_EQ(runs.back().x1, width);
    for (std::size_t i = 0; i < runs.size(); ++i) {
        const teleaid::Run& r = runs[i];
        EXPECT_EQ(r.y, y);
        ASSERT_LT(r.x0, r.x1);
        if (i > 0) {
            EXPECT_EQ(r.x0, runs[i - 1].x1);
            EXPECT_NE(r.dark, runs[i - 1].dark);
            const int x = r.x0;
            if (r.dark)
                EXPECT_LT(row[x], lo[x]) << "x " << x;
            else
                EXPECT_GE(row[x], hi[x]) << "x " << x;
        }
        for (int x = r.x0 + 1; x < r.x1; ++x) {
            if (r.dark)
                EXPECT_LT(row[x], hi[x]) << "x " << x;
            else
                EXPECT_GE(row[x], lo[x]) << "x " << x;
        }
    }
}

TEST(Runs, SimdAndScalarAgreeOnRandomRows) {
    std::mt19937 rng(41);
    std::uniform_int_distribution<int> wd(1, 1000), px(0, 255), band(0, 40), mode(0, 2);
    std::vector<int> widths = {1, 2, 63, 64, 65, 127, 128, 129, 640, 1000};
    for (int i = 0; i < 400; ++i) widths.push_back(wd(rng));
    for (int width : widths) {
        std::vector<std::uint8_t> row(width), lo(width), hi(width);
        const int m = mode(rng);
        int level = px(rng);
        for (int x = 0; x < width; ++x) {
            if (m == 0) {
                row[x] = static_cast<std::uint8_t>(px(rng));  // white noise: many runs
            } else {
                if (px(rng) < 20) level = px(rng);  // piecewise flat with noise: long runs
                row[x] = clamp_u8(level + (px(rng) - 128) / 16);
            }
            const int l = m == 2 ? 128 : px(rng);
            lo[x] = static_cast<std::uint8_t>(l);
            hi[x] = static_cast<std::uint8_t>(std::min(255, l + (m == 2 ? 0 : band(rng))));
        }
        std::vector<teleaid::Run> a(width + 1), b(width + 1);
        const std::size_t na = runs_of_row(row.data(), lo.data(), hi.data(), width, 17, a.data());
        const std::size_t nb = runs_of_row_scalar(row.data(), lo.data(), hi.data(), width, 17, b.data());
        ASSERT_EQ(na, nb) << "width " << width;
        for (std::size_t k = 0; k < na; ++k) {
            EXPECT_EQ(a[k].x0, b[k].x0) << "width " << width << " run " << k;
            EXPECT_EQ(a[k].x1, b[k].x1) << "width " << width << " run " << k;
            EXPECT_EQ(a[k].y, b[k].y);
            EXPECT_EQ(a[k].dark, b[k].dark) << "width " << width << " run " << k;
        }
        a.resize(na);
        check_runs_rule(row, lo, hi, a, 17);
        if (HasFailure()) return;
    }
}

TEST(Runs, HysteresisKeepsNoiseInsideTheBandFromSplitting) {
    // Values oscillating between 118 and 138 inside the band [lo, hi) = [110, 150): one run.
    const int width = 200;
    std::vector<std::uint8_t> row(width), lo(width, 110), hi(width, 150);
    for (int x = 0; x < width; ++x) row[x] = x % 2 ? 118 : 138;
    row[0] = 200;  // starts bright
    std::vector<teleaid::Run> runs(width + 1);
    ASSERT_EQ(runs_of_row(row.data(), lo.data(), hi.data(), width, 0, runs.data()), 1u);
    EXPECT_EQ(runs[0].dark, 0);
    row[100] = 100;  // one pixel below lo: dark from there to the end (never ≥ hi again)
    ASSERT_EQ(runs_of_row(row.data(), lo.data(), hi.data(), width, 0, runs.data()), 2u);
    EXPECT_EQ(runs[1].x0, 100);
    EXPECT_EQ(runs[1].x1, width);
    EXPECT_EQ(runs[1].dark, 1);
}

// ---------------------------------------------------------------------------------------------
// Connected components

// Per-pixel classification with a single threshold t (lo = hi = t): dark iff value < t.
struct Labels {
    std::vector<int> label;  // per pixel
    std::vector<Component> comps;
};

// Brute-force flood fill: dark 8-connected, bright 4-connected; moments accumulated per pixel.
Labels brute_force_components(ImageView img, int t) {
    const int W = img.width, H = img.height;
    Labels out;
    out.label.assign(static_cast<std::size_t>(W) * H, -1);
    std::vector<int> stack;
    for (int y0 = 0; y0 < H; ++y0)
        for (int x0 = 0; x0 < W; ++x0) {
            if (out.label[y0 * W + x0] >= 0) continue;
            const bool dark = img.at(x0, y0) < t;
            const int id = static_cast<int>(out.comps.size());
            Component c;
            c.dark = dark;
            c.x_min = c.x_max = x0;
            c.y_min = c.y_max = y0;
            stack.assign(1, y0 * W + x0);
            out.label[y0 * W + x0] = id;
            while (!stack.empty()) {
                const int p = stack.back();
                stack.pop_back();
                const std::int64_t x = p % W, y = p / W;
                ++c.area;
                c.sx += x;
                c.sy += y;
                c.sxx += x * x;
                c.sxy += x * y;
                c.syy += y * y;
                c.x_min = std::min<int>(c.x_min, x);
                c.x_max = std::max<int>(c.x_max, x);
                c.y_min = std::min<int>(c.y_min, y);
                c.y_max = std::max<int>(c.y_max, y);
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        if (dx == 0 && dy == 0) continue;
                        if (!dark && dx != 0 && dy != 0) continue;
                        const int nx = static_cast<int>(x) + dx, ny = static_cast<int>(y) + dy;
                        if (nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
                        if (out.label[ny * W + nx] >= 0 || (img.at(nx, ny) < t) != dark) continue;
                        out.label[ny * W + nx] = id;
                        stack.push_back(ny * W + nx);
                    }
            }
            out.comps.push_back(c);
        }
    return out;
}

void expect_same_moments(const Component& a, const Component& b) {
    EXPECT_EQ(a.dark, b.dark);
    EXPECT_EQ(a.area, b.area);
    EXPECT_EQ(a.sx, b.sx);
    EXPECT_EQ(a.sy, b.sy);
    EXPECT_EQ(a.sxx, b.sxx);
    EXPECT_EQ(a.sxy, b.sxy);
    EXPECT_EQ(a.syy, b.syy);
    EXPECT_EQ(a.x_min, b.x_min);
    EXPECT_EQ(a.x_max, b.x_max);
    EXPECT_EQ(a.y_min, b.y_min);
    EXPECT_EQ(a.y_max, b.y_max);
}

// Labels `img` at threshold t and compares with the brute force: the same partition of the pixels
// (component_at), the same moments, and runs consistent with component_at.
void check_against_brute_force(ImageView img, int t) {
    UniformThreshold u{static_cast<std::uint8_t>(t), static_cast<std::uint8_t>(t)};
    ConnectedComponents cc;
    cc.configure(img.width, img.height);
    cc.label(img, u.tiles());
    const Labels bf = brute_force_components(img, t);
    ASSERT_EQ(cc.components().size(), bf.comps.size());
    std::map<std::uint32_t, int> to_bf;
    std::map<int, std::uint32_t> from_bf;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const std::uint32_t c = cc.component_at(x, y);
            ASSERT_LT(c, cc.components().size());
            const int b = bf.label[y * img.width + x];
            auto [it, fresh] = to_bf.emplace(c, b);
            ASSERT_EQ(it->second, b) << "component " << c << " spans two true components at " << x << "," << y;
            auto [it2, fresh2] = from_bf.emplace(b, c);
            ASSERT_EQ(it2->second, c) << "true component " << b << " split at " << x << "," << y;
            EXPECT_EQ(cc.components()[c].dark, img.at(x, y) < t);
        }
    for (const auto& [c, b] : to_bf) expect_same_moments(cc.components()[c], bf.comps[b]);
    for (const teleaid::Run& r : cc.runs())
        for (int x = r.x0; x < r.x1; ++x) ASSERT_EQ(cc.component_at(x, r.y), r.component);
    // Covariance from the moments equals the per-pixel covariance.
    for (const auto& [c, b] : to_bf) {
        const Component& k = bf.comps[b];
        if (k.area < 2) continue;
        double mx = 0, my = 0, cxx = 0, cxy = 0, cyy = 0;
        int n = 0;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x)
                if (bf.label[y * img.width + x] == b) {
                    mx += x;
                    my += y;
                    ++n;
                }
        mx /= n;
        my /= n;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x)
                if (bf.label[y * img.width + x] == b) {
                    cxx += (x - mx) * (x - mx);
                    cxy += (x - mx) * (y - my);
                    cyy += (y - my) * (y - my);
                }
        const Eigen::Matrix2d cov = cc.components()[c].covariance();
        EXPECT_NEAR(cov(0, 0), cxx / n, 1e-6 * (1 + cxx / n));
        EXPECT_NEAR(cov(0, 1), cxy / n, 1e-6 * (1 + std::abs(cxy / n)));
        EXPECT_NEAR(cov(1, 1), cyy / n, 1e-6 * (1 + cyy / n));
        if (c > 40) break;  // a sample is enough (quadratic cost)
    }
}

TEST(ConnectedComponents, RingGivesRingHoleAndBackground) {
    const int W = 200, H = 180;
    const double cx = 100.3, cy = 90.7, r_out = 40.0, r_in = 20.0;
    Image img(W, H, 220);
    std::int64_t ring_area = 0, hole_area = 0;
    double hole_sx = 0, hole_sy = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double d = std::hypot(x - cx, y - cy);
            if (d < r_in) {
                ++hole_area;
                hole_sx += x;
                hole_sy += y;
            } else if (d < r_out) {
                img.at(x, y) = 30;
                ++ring_area;
            }
        }
    ConnectedComponents cc;
    cc.configure(W, H);
    UniformThreshold u{125, 125};
    cc.label(img.view(), u.tiles());
    ASSERT_EQ(cc.components().size(), 3u);
    const Component& ring = cc.components()[cc.component_at(static_cast<int>(cx + 30), static_cast<int>(cy))];
    const Component& hole = cc.components()[cc.component_at(static_cast<int>(cx), static_cast<int>(cy))];
    const Component& bg = cc.components()[cc.component_at(0, 0)];
    EXPECT_TRUE(ring.dark);
    EXPECT_FALSE(hole.dark);
    EXPECT_FALSE(bg.dark);
    EXPECT_NE(&hole, &bg);
    EXPECT_EQ(ring.area, ring_area);
    EXPECT_EQ(hole.area, hole_area);
    EXPECT_EQ(bg.area, std::int64_t(W) * H - ring_area - hole_area);
    // Analytic: the hole is a disk of radius 20, centred at (100.3, 90.7).
    EXPECT_NEAR(double(hole.area), kPi * r_in * r_in, 2.0 * kPi * r_in * 0.25);
    EXPECT_NEAR(double(ring.area), kPi * (r_out * r_out - r_in * r_in), 2.0 * kPi * (r_out + r_in) * 0.25);
    EXPECT_NEAR(hole.centroid().x(), cx, 0.05);
    EXPECT_NEAR(hole.centroid().y(), cy, 0.05);
    EXPECT_NEAR(hole.centroid().x(), hole_sx / hole_area, 1e-9);
    EXPECT_NEAR(hole.centroid().y(), hole_sy / hole_area, 1e-9);
    EXPECT_NEAR(ring.centroid().x(), cx, 0.05);
    EXPECT_NEAR(ring.centroid().y(), cy, 0.05);
    // A uniform disk of radius r has variance r²/4 along every axis.
    EXPECT_NEAR(hole.covariance()(0, 0), r_in * r_in / 4.0, 0.05 * r_in * r_in / 4.0);
    EXPECT_NEAR(hole.covariance()(1, 1), r_in * r_in / 4.0, 0.05 * r_in * r_in / 4.0);
    EXPECT_NEAR(hole.covariance()(0, 1), 0.0, 0.02 * r_in * r_in / 4.0);  // lattice effect ≈ 0.7
    // Bounding boxes: the hole strictly inside the ring's.
    EXPECT_GT(hole.x_min, ring.x_min);
    EXPECT_GT(hole.y_min, ring.y_min);
    EXPECT_LT(hole.x_max, ring.x_max);
    EXPECT_LT(hole.y_max, ring.y_max);
    EXPECT_EQ(ring.x_min, static_cast<int>(std::ceil(cx - r_out)));  // 60.3 → first pixel 61
    EXPECT_EQ(ring.x_max, static_cast<int>(std::floor(cx + r_out)));
    EXPECT_FALSE(ring.touches_border(W, H));
    EXPECT_TRUE(bg.touches_border(W, H));
}

TEST(ConnectedComponents, DarkIsEightConnectedBrightIsFourConnected) {
    UniformThreshold u{128, 128};
    {
        // Two dark pixels touching at a corner on white: one dark component.
        Image img(6, 6, 255);
        img.at(2, 2) = 0;
        img.at(3, 3) = 0;
        ConnectedComponents cc;
        cc.configure(6, 6);
        cc.label(img.view(), u.tiles());
        EXPECT_EQ(cc.component_at(2, 2), cc.component_at(3, 3));
        EXPECT_EQ(cc.components()[cc.component_at(2, 2)].area, 2);
        EXPECT_EQ(cc.components().size(), 2u);  // the dark pair and the white around it
    }
    {
        // Two bright pixels touching at a corner on black: two bright components.
        Image img(6, 6, 0);
        img.at(2, 2) = 255;
        img.at(3, 3) = 255;
        ConnectedComponents cc;
        cc.configure(6, 6);
        cc.label(img.view(), u.tiles());
        EXPECT_NE(cc.component_at(2, 2), cc.component_at(3, 3));
        EXPECT_EQ(cc.components()[cc.component_at(2, 2)].area, 1);
        EXPECT_EQ(cc.components()[cc.component_at(3, 3)].area, 1);
        EXPECT_EQ(cc.component_at(3, 2), cc.component_at(0, 0));  // the black is one piece
        EXPECT_EQ(cc.components().size(), 3u);
    }
    {
        // A one-pixel checkerboard: all dark squares form one component, each bright one its own.
        const int N = 10;
        Image img(N, N);
        for (int y = 0; y < N; ++y)
            for (int x = 0; x < N; ++x) img.at(x, y) = (x + y) % 2 ? 255 : 0;
        ConnectedComponents cc;
        cc.configure(N, N);
        cc.label(img.view(), u.tiles());
        int dark = 0, bright = 0;
        for (const Component& c : cc.components()) {
            if (c.dark) {
                ++dark;
                EXPECT_EQ(c.area, N * N / 2);
            } else {
                ++bright;
                EXPECT_EQ(c.area, 1);
            }
        }
        EXPECT_EQ(dark, 1);
        EXPECT_EQ(bright, N * N / 2);
    }
}

TEST(ConnectedComponents, MomentsMatchBruteForceOnRandomImages) {
    std::mt19937 rng(42);
    {
        // Salt and pepper: many tiny components of both polarities.
        Image img(131, 77);
        std::bernoulli_distribution dark(0.45);
        for (int y = 0; y < 77; ++y)
            for (int x = 0; x < 131; ++x) img.at(x, y) = dark(rng) ? 10 : 240;
        check_against_brute_force(img.view(), 128);
    }
    {
        // Smooth random blobs with grey levels and noise: large twisted components, U shapes
        // whose arms merge rows later (the union-find's job).
        const int W = 257, H = 143;
        Image img(W, H);
        std::uniform_real_distribution<double> ph(0.0, 2.0 * kPi), fr(0.03, 0.2);
        std::normal_distribution<double> n(0.0, 12.0);
        double a[4], b[4], p[4], q[4];
        for (int k = 0; k < 4; ++k) a[k] = fr(rng), b[k] = fr(rng), p[k] = ph(rng), q[k] = ph(rng);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                double v = 128.0;
                for (int k = 0; k < 4; ++k) v += 40.0 * std::sin(a[k] * x + p[k]) * std::cos(b[k] * y + q[k]);
                img.at(x, y) = clamp_u8(v + n(rng));
            }
        check_against_brute_force(img.view(), 128);
        check_against_brute_force(img.view(), 90);
    }
}

TEST(ConnectedComponents, HonoursStrideAndCrops) {
    // The same picture packed and in a padded buffer whose padding has the opposite polarity.
    const int W = 150, H = 90;
    Image packed(W, H, 230);
    PaddedImage padded(W, H, 50, 0);
    std::mt19937 rng(43);
    std::uniform_int_distribution<int> cxd(10, W - 10), cyd(10, H - 10), rd(3, 12);
    for (int k = 0; k < 12; ++k) {
        const int cx = cxd(rng), cy = cyd(rng), r = rd(rng);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r) packed.at(x, y) = 15;
    }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) padded.at(x, y) = packed.at(x, y);
    UniformThreshold u{120, 120};
    ConnectedComponents a, b;
    a.configure(W, H);
    b.configure(W + 50, H);
    a.label(packed.view(), u.tiles());
    b.label(padded.view(), u.tiles());
    ASSERT_EQ(a.components().size(), b.components().size());
    for (std::size_t i = 0; i < a.components().size(); ++i) expect_same_moments(a.components()[i], b.components()[i]);
    check_against_brute_force(padded.view(), 120);

    // A crop is labelled in its own coordinates.
    const ImageView crop = padded.view().crop(40, 20, 70, 50);
    Image copy(70, 50);
    for (int y = 0; y < 50; ++y)
        for (int x = 0; x < 70; ++x) copy.at(x, y) = packed.at(40 + x, 20 + y);
    ConnectedComponents c1, c2;
    c1.label(crop, u.tiles());  // label() sizes itself when not configured
    c2.label(copy.view(), u.tiles());
    ASSERT_EQ(c1.components().size(), c2.components().size());
    for (std::size_t i = 0; i < c1.components().size(); ++i)
        expect_same_moments(c1.components()[i], c2.components()[i]);
    EXPECT_EQ(c1.width(), 70);
    EXPECT_EQ(c1.height(), 50);
}

TEST(ConnectedComponents, TileThresholdsAreAppliedPerTile) {
    // Left half thresholded at 100, right half at 200; a flat image of 150 is bright on the left
    // and dark on the right, split exactly at the tile boundary.
    const int W = 64, H = 16;
    Image img(W, H, 150);
    std::vector<std::uint8_t> lo(4 * 1), hi(4 * 1);
    lo = {100, 100, 200, 200};
    hi = lo;
    TileThresholds th{16, 4, 1, lo.data(), hi.data()};
    ConnectedComponents cc;
    cc.configure(W, H);
    cc.label(img.view(), th);
    ASSERT_EQ(cc.components().size(), 2u);
    const Component& left = cc.components()[cc.component_at(0, 0)];
    const Component& right = cc.components()[cc.component_at(W - 1, H - 1)];
    EXPECT_FALSE(left.dark);
    EXPECT_TRUE(right.dark);
    EXPECT_EQ(left.x_max, 31);
    EXPECT_EQ(right.x_min, 32);
    EXPECT_EQ(left.area, 32 * H);
}

TEST(ConnectedComponents, MergeMomentsAddsPixelSets) {
    Component a, b;
    a.area = 3;
    a.sx = 6;
    a.sy = 3;
    a.sxx = 14;
    a.sxy = 6;
    a.syy = 3;
    a.x_min = 1;
    a.x_max = 3;
    a.y_min = a.y_max = 1;  // pixels (1,1) (2,1) (3,1)
    b.area = 1;
    b.sx = 0;
    b.sy = 5;
    b.sxx = 0;
    b.sxy = 0;
    b.syy = 25;
    b.x_min = b.x_max = 0;
    b.y_min = b.y_max = 5;  // pixel (0,5)
    const Component m = merge_moments(a, b);
    EXPECT_EQ(m.area, 4);
    EXPECT_EQ(m.sx, 6);
    EXPECT_EQ(m.sy, 8);
    EXPECT_EQ(m.sxx, 14);
    EXPECT_EQ(m.syy, 28);
    EXPECT_EQ(m.x_min, 0);
    EXPECT_EQ(m.x_max, 3);
    EXPECT_EQ(m.y_min, 1);
    EXPECT_EQ(m.y_max, 5);
    EXPECT_NEAR(m.centroid().x(), 1.5, 1e-15);
    EXPECT_NEAR(m.centroid().y(), 2.0, 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Ellipse fit

Eigen::Vector2d ellipse_point(const Eigen::Vector2d& c, double a, double b, double angle, double t) {
    const Eigen::Vector2d local(a * std::cos(t), b * std::sin(t));
    return c + Eigen::Rotation2Dd(angle) * local;
}

// Conic of the ellipse (p − c)ᵀ Rᵀ diag(1/a², 1/b²) R (p − c) = 1, built by hand.
Conic conic_of_ellipse(const Eigen::Vector2d& c, double a, double b, double angle) {
    const Eigen::Matrix2d R = Eigen::Rotation2Dd(angle).toRotationMatrix();
    const Eigen::Matrix2d A = R * Eigen::Vector2d(1.0 / (a * a), 1.0 / (b * b)).asDiagonal() * R.transpose();
    Conic k;
    k.C.topLeftCorner<2, 2>() = A;
    k.C.topRightCorner<2, 1>() = -A * c;
    k.C.bottomLeftCorner<1, 2>() = (-A * c).transpose();
    k.C(2, 2) = c.dot(A * c) - 1.0;
    return k;
}

double angle_diff_mod_pi(double a, double b) {
    double d = std::fmod(a - b, kPi);
    if (d > kPi / 2) d -= kPi;
    if (d < -kPi / 2) d += kPi;
    return std::abs(d);
}

// The fitted conic in the fitter's local coordinates → parameters in image coordinates.
EllipseParams global_params(const EllipseFitter& f, const Conic& local) {
    EllipseParams p;
    EXPECT_TRUE(ellipse_params(local, p));
    p.centre = f.from_local(p.centre);
    p.semi_major *= f.scale();
    p.semi_minor *= f.scale();
    return p;
}

TEST(EllipseFit, RecoversExactEllipse) {
    const Eigen::Vector2d c(312.4, 201.7);
    const double a = 37.5, b = 21.25, ang = 0.6;
    EllipseFitter f(Eigen::Vector2d(310.0, 205.0), 30.0);
    for (int i = 0; i < 40; ++i) f.add(ellipse_point(c, a, b, ang, 2.0 * kPi * i / 40.0 + 0.1));
    EXPECT_EQ(f.count(), 40);
    Conic local;
    ASSERT_TRUE(f.fit(local));
    const EllipseParams p = global_params(f, local);
    EXPECT_NEAR(p.centre.x(), c.x(), 1e-9);
    EXPECT_NEAR(p.centre.y(), c.y(), 1e-9);
    EXPECT_NEAR(p.semi_major, a, 1e-9);
    EXPECT_NEAR(p.semi_minor, b, 1e-9);
    EXPECT_LT(angle_diff_mod_pi(p.angle, ang), 1e-9);
    // Every point of the ellipse is on the fitted conic.
    for (double t = 0.0; t < 2 * kPi; t += 0.3)
        EXPECT_NEAR(conic_distance(local, f.to_local(ellipse_point(c, a, b, ang, t))), 0.0, 1e-10);
}

TEST(EllipseFit, RecoversEllipseFromAnArc) {
    // Half the ellipse only: still determined by exact points.
    const Eigen::Vector2d c(-50.0, 80.0);
    const double a = 12.0, b = 9.0, ang = -1.1;
    EllipseFitter f(Eigen::Vector2d(-48.0, 79.0), 10.0);
    for (int i = 0; i < 20; ++i) f.add(ellipse_point(c, a, b, ang, kPi * i / 19.0));
    Conic local;
    ASSERT_TRUE(f.fit(local));
    const EllipseParams p = global_params(f, local);
    EXPECT_NEAR((p.centre - c).norm(), 0.0, 1e-8);
    EXPECT_NEAR(p.semi_major, a, 1e-8);
    EXPECT_NEAR(p.semi_minor, b, 1e-8);
    EXPECT_LT(angle_diff_mod_pi(p.angle, ang), 1e-8);
}

TEST(EllipseFit, NoisyPointsApproximately) {
    std::mt19937 rng(51);
    std::normal_distribution<double> n(0.0, 0.1);
    const Eigen::Vector2d c(150.0, 120.0);
    const double a = 25.0, b = 15.0, ang = 2.3;
    for (int trial = 0; trial < 20; ++trial) {
        EllipseFitter f(c + Eigen::Vector2d(1.5, -2.0), 20.0);
        for (int i = 0; i < 64; ++i)
            f.add(ellipse_point(c, a, b, ang, 2.0 * kPi * i / 64.0) + Eigen::Vector2d(n(rng), n(rng)));
        Conic local;
        ASSERT_TRUE(f.fit(local));
        const EllipseParams p = global_params(f, local);
        // σ = 0.1 px on 64 points: the centre to a few hundredths of a pixel.
        EXPECT_LT((p.centre - c).norm(), 0.08);
        EXPECT_NEAR(p.semi_major, a, 0.15);
        EXPECT_NEAR(p.semi_minor, b, 0.15);
        EXPECT_LT(angle_diff_mod_pi(p.angle, ang), 0.02);
    }
}

TEST(EllipseFit, TooFewOrCollinearPointsFail) {
    EllipseFitter few(Eigen::Vector2d::Zero(), 1.0);
    for (int i = 0; i < 5; ++i) few.add(ellipse_point({0, 0}, 2, 1, 0, i));
    Conic k;
    EXPECT_FALSE(few.fit(k));
    EllipseFitter line(Eigen::Vector2d::Zero(), 10.0);
    for (int i = 0; i < 30; ++i) line.add(Eigen::Vector2d(i, 2.0 * i + 1.0));
    EXPECT_FALSE(line.fit(k));
}

TEST(EllipseParams, HandBuiltConics) {
    {
        // (x − 3)² + (y + 2)² = 25
        Conic k;
        k.C << 1, 0, -3, 0, 1, 2, -3, 2, 9 + 4 - 25;
        EllipseParams p;
        ASSERT_TRUE(ellipse_params(k, p));
        EXPECT_NEAR(p.centre.x(), 3.0, 1e-12);
        EXPECT_NEAR(p.centre.y(), -2.0, 1e-12);
        EXPECT_NEAR(p.semi_major, 5.0, 1e-12);
        EXPECT_NEAR(p.semi_minor, 5.0, 1e-12);
    }
    {
        // x²/16 + y²/4 = 1, written with an arbitrary negative scale.
        Conic k;
        k.C << 1.0 / 16, 0, 0, 0, 1.0 / 4, 0, 0, 0, -1;
        k.C *= -7.5;
        EllipseParams p;
        ASSERT_TRUE(ellipse_params(k, p));
        EXPECT_NEAR(p.centre.norm(), 0.0, 1e-12);
        EXPECT_NEAR(p.semi_major, 4.0, 1e-12);
        EXPECT_NEAR(p.semi_minor, 2.0, 1e-12);
        EXPECT_LT(angle_diff_mod_pi(p.angle, 0.0), 1e-12);
    }
    {
        // Rotated by 30°, semi-axes 7 and 3, centre (10, 20).
        const Conic k = conic_of_ellipse({10.0, 20.0}, 7.0, 3.0, 30.0 * kDeg);
        EllipseParams p;
        ASSERT_TRUE(ellipse_params(k, p));
        EXPECT_NEAR(p.centre.x(), 10.0, 1e-10);
        EXPECT_NEAR(p.centre.y(), 20.0, 1e-10);
        EXPECT_NEAR(p.semi_major, 7.0, 1e-10);
        EXPECT_NEAR(p.semi_minor, 3.0, 1e-10);
        EXPECT_LT(angle_diff_mod_pi(p.angle, 30.0 * kDeg), 1e-10);
        // conic_distance ≈ signed distance for points just off the ellipse along the major axis.
        const Eigen::Vector2d on =
            Eigen::Vector2d(10.0, 20.0) + 7.0 * Eigen::Vector2d(std::cos(30 * kDeg), std::sin(30 * kDeg));
        const Eigen::Vector2d out = on + 0.01 * Eigen::Vector2d(std::cos(30 * kDeg), std::sin(30 * kDeg));
        EXPECT_NEAR(conic_distance(k, on), 0.0, 1e-12);
        EXPECT_NEAR(std::abs(conic_distance(k, out)), 0.01, 2e-4);
    }
    {
        // Hyperbola x² − y² = 1 and an imaginary ellipse x² + y² = −1: not ellipses.
        Conic h;
        h.C << 1, 0, 0, 0, -1, 0, 0, 0, -1;
        EllipseParams p;
        EXPECT_FALSE(ellipse_params(h, p));
        Conic im;
        im.C << 1, 0, 0, 0, 1, 0, 0, 0, 1;
        EXPECT_FALSE(ellipse_params(im, p));
        Conic parabola;  // y = x²: det A = 0
        parabola.C << 1, 0, 0, 0, 0, -0.5, 0, -0.5, 0;
        EXPECT_FALSE(ellipse_params(parabola, p));
    }
}

// Homography of the target plane (z = 0, mm) into ideal pixels for a pose: H = K [r1 r2 t].
Eigen::Matrix3d plane_homography(const Eigen::Matrix3d& K, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    Eigen::Matrix3d M;
    M.col(0) = R.col(0);
    M.col(1) = R.col(1);
    M.col(2) = t;
    return K * M;
}

Conic image_conic(const Eigen::Matrix3d& H, const Eigen::Matrix3d& C_plane) {
    const Eigen::Matrix3d Hi = H.inverse();
    Conic k;
    k.C = Hi.transpose() * C_plane * Hi;
    return k;
}

Eigen::Matrix3d circle_conic(double cx, double cy, double r) {
    Eigen::Matrix3d C;
    C << 1, 0, -cx, 0, 1, -cy, -cx, -cy, cx * cx + cy * cy - r * r;
    return C;
}

TEST(ConcentricCentre, RecoversProjectedCentreUnderStrongPerspective) {
    Eigen::Matrix3d K;
    K << 580, 0, 319.5, 0, 580, 239.5, 0, 0, 1;
    // Circles of radius 10 and 5 mm about the plane's (20, −15) mm; a 60° 3D tilt at 120 mm.
    const double ox = 20.0, oy = -15.0;
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(60.0 * kDeg, Eigen::Vector3d(1.0, 0.4, 0.0).normalized()).toRotationMatrix() *
        Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d t(-30.0, 25.0, 120.0);
    const Eigen::Matrix3d H = plane_homography(K, R, t);
    const Eigen::Vector3d ch = H * Eigen::Vector3d(ox, oy, 1.0);
    const Eigen::Vector2d true_centre = ch.head<2>() / ch.z();
    const Conic inner = image_conic(H, circle_conic(ox, oy, 5.0));
    const Conic outer = image_conic(H, circle_conic(ox, oy, 10.0));

    // The images of the circles are ellipses whose own centres miss the projected centre.
    EllipseParams pi, po;
    ASSERT_TRUE(ellipse_params(inner, pi));
    ASSERT_TRUE(ellipse_params(outer, po));
    EXPECT_GT((po.centre - true_centre).norm(), 0.1);
    EXPECT_GT((pi.centre - true_centre).norm(), 0.1 / 4.0);
    EXPECT_GT(po.semi_major / po.semi_minor, 1.5);  // strongly foreshortened

    ConcentricCentre cc;
    ASSERT_TRUE(concentric_centre(inner, outer, cc));
    EXPECT_NEAR(cc.centre.x(), true_centre.x(), 1e-9);
    EXPECT_NEAR(cc.centre.y(), true_centre.y(), 1e-9);
    EXPECT_NEAR(cc.ratio_sq, 4.0, 1e-9);
    EXPECT_LT(cc.degeneracy, 1e-9);

    // Conics are defined up to scale (of either sign): the answer must not change.
    Conic inner_s = inner, outer_s = outer;
    inner_s.C *= -3.7e4;
    outer_s.C *= 0.01;
    ConcentricCentre cs;
    ASSERT_TRUE(concentric_centre(inner_s, outer_s, cs));
    EXPECT_NEAR((cs.centre - true_centre).norm(), 0.0, 1e-9);
    EXPECT_NEAR(cs.ratio_sq, 4.0, 1e-9);
    EXPECT_LT(cs.degeneracy, 1e-9);
}

TEST(ConcentricCentre, NonConcentricPairMatchesAnalyticInvariants) {
    // Inner circle radius r1 centred at (s, 0), outer r2 at the origin. The eigenvalues of
    // C1⁻¹ C2 are projective invariants (up to a common scale): det(C2 − λ C1) = 0 gives λ = 1 (the
    // y direction) and r1² λ² − (r1² + r2² − s²) λ + r2² = 0. For s = 0 they are {1, 1, 4}.
    Eigen::Matrix3d K;
    K << 580, 0, 319.5, 0, 580, 239.5, 0, 0, 1;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(40.0 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Matrix3d H = plane_homography(K, R, Eigen::Vector3d(10.0, -5.0, 200.0));
    const double r1 = 5.0, r2 = 10.0;
    double last_degeneracy = -1.0, last_ratio = 5.0;
    for (double s : {0.5, 1.0, 2.0, 3.0, 4.0}) {
        const double b = r1 * r1 + r2 * r2 - s * s, disc = b * b - 4.0 * r1 * r1 * r2 * r2;
        const double l_hi = (b + std::sqrt(disc)) / (2.0 * r1 * r1), l_lo = (b - std::sqrt(disc)) / (2.0 * r1 * r1);
        const double pair_mean = 0.5 * (1.0 + l_lo);
        const double expected_ratio = l_hi / pair_mean;
        const double expected_degeneracy = std::abs(l_lo - 1.0) / std::abs(l_hi - pair_mean);
        const Conic inner = image_conic(H, circle_conic(s, 0.0, r1));
        const Conic outer = image_conic(H, circle_conic(0.0, 0.0, r2));
        ConcentricCentre cc;
        ASSERT_TRUE(concentric_centre(inner, outer, cc)) << "shift " << s;
        EXPECT_NEAR(cc.ratio_sq, expected_ratio, 1e-8) << "shift " << s;
        EXPECT_NEAR(cc.degeneracy, expected_degeneracy, 1e-8) << "shift " << s;
        // Moving the inner circle off centre moves both numbers monotonically away from a pair's.
        EXPECT_GT(cc.degeneracy, last_degeneracy);
        EXPECT_LT(cc.ratio_sq, last_ratio);
        last_degeneracy = cc.degeneracy;
        last_ratio = cc.ratio_sq;
    }
    EXPECT_GT(last_degeneracy, 0.1);   // s = 4: 0.165
    EXPECT_LT(last_ratio, 4.0 * 0.7);  // s = 4: 2.64
    // Intersecting circles (s = 6 > r2 − r1): the other two eigenvalues are complex; either no
    // answer or a ratio nowhere near 4.
    {
        const Conic inner = image_conic(H, circle_conic(6.0, 0.0, r1));
        const Conic outer = image_conic(H, circle_conic(0.0, 0.0, r2));
        ConcentricCentre cc;
        if (concentric_centre(inner, outer, cc)) {
            EXPECT_GT(std::abs(cc.ratio_sq - 4.0), 2.0) << cc.ratio_sq;
        }
    }
    // Concentric but with the wrong radius ratio (10 / 8): ratio² = 1.5625, far from 4.
    const Conic inner = image_conic(H, circle_conic(0.0, 0.0, 8.0));
    const Conic outer = image_conic(H, circle_conic(0.0, 0.0, 10.0));
    ConcentricCentre cc;
    ASSERT_TRUE(concentric_centre(inner, outer, cc));
    EXPECT_NEAR(cc.ratio_sq, 1.5625, 1e-9);
    EXPECT_LT(cc.degeneracy, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Planar pose

CameraModel pose_camera() {
    CameraModel cam;
    cam.distortion = {-0.25, 0.08, 0.0, 0.0, 0.0};
    return cam;
}

std::vector<Eigen::Vector3d> target_points() {
    const TargetModel t;
    return {t.points_mm.begin(), t.points_mm.end()};
}

// A random pose with the whole target in view, the printed face towards the camera.
Transform random_view_pose(std::mt19937& rng, const CameraModel& cam, double depth_lo, double depth_hi,
                           double max_tilt) {
    std::uniform_real_distribution<double> depth(depth_lo, depth_hi), tilt(0.0, max_tilt), az(-kPi, kPi),
        off(-0.35, 0.35);
    const auto model = target_points();
    for (int attempt = 0; attempt < 100000; ++attempt) {
        const double z = depth(rng), a = az(rng);
        const Eigen::Matrix3d R =
            Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d(std::cos(a), std::sin(a), 0.0)).toRotationMatrix() *
            Eigen::AngleAxisd(az(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
        const Transform T = make_transform(R, Eigen::Vector3d(off(rng) * z, off(rng) * z, z));
        bool ok = true;
        for (const auto& P : model) {
            const Eigen::Vector3d pc = T * P;
            if (pc.z() < 50.0) {
                ok = false;
                break;
            }
            const Eigen::Vector2d n(pc.x() / pc.z(), pc.y() / pc.z());
            if (n.norm() > 0.75) {
                ok = false;
                break;
            }  // stay within the lens's sane field
            const Eigen::Vector2d uv = cam.project(pc);
            if (uv.x() < 5 || uv.y() < 5 || uv.x() > cam.width - 6 || uv.y() > cam.height - 6) {
                ok = false;
                break;
            }
        }
        if (ok) return T;
    }
    ADD_FAILURE() << "no pose found";
    return Transform::Identity();
}

// Angle between two rotations, accurate down to 1e-16 rad (unlike an acos of the trace).
double rotation_error(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    return 2.0 * std::asin(std::min(1.0, (a - b).norm() / (2.0 * std::sqrt(2.0))));
}

std::vector<Eigen::Vector2d> project_all(const CameraModel& cam, const Transform& T,
                                         const std::vector<Eigen::Vector3d>& model) {
    std::vector<Eigen::Vector2d> out;
    for (const auto& P : model) out.push_back(cam.project(T * P));
    return out;
}

TEST(PlanarPose, HomographyDltExactOnExactData) {
    std::mt19937 rng(61);
    const auto model3 = target_points();
    std::vector<Eigen::Vector2d> model;
    for (const auto& p : model3) model.push_back(p.head<2>());
    for (int trial = 0; trial < 50; ++trial) {
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        Eigen::Matrix3d Ht;
        Ht << 2.0 + u(rng), 0.3 * u(rng), 300 + 50 * u(rng), 0.3 * u(rng), 2.0 + u(rng), 200 + 50 * u(rng),
            1e-3 * u(rng), 1e-3 * u(rng), 1.0;
        std::vector<Eigen::Vector2d> img;
        for (const auto& m : model) {
            const Eigen::Vector3d x = Ht * Eigen::Vector3d(m.x(), m.y(), 1.0);
            img.push_back(x.head<2>() / x.z());
        }
        Eigen::Matrix3d H;
        ASSERT_TRUE(homography_dlt(model, img, H));
        EXPECT_LT((H / H(2, 2) - Ht / Ht(2, 2)).cwiseAbs().maxCoeff() / Ht.cwiseAbs().maxCoeff(), 1e-10);
        // Also maps a point that was not among the inputs.
        const Eigen::Vector3d q = H * Eigen::Vector3d(10.0, 5.0, 1.0), qt = Ht * Eigen::Vector3d(10.0, 5.0, 1.0);
        EXPECT_LT((q.head<2>() / q.z() - qt.head<2>() / qt.z()).norm(), 1e-8);
    }
    // Fewer than four points or mismatched sizes: false.
    Eigen::Matrix3d H;
    EXPECT_FALSE(homography_dlt(std::span(model).first(3), std::span<const Eigen::Vector2d>(model).first(3), H));
    EXPECT_FALSE(homography_dlt(model, std::span<const Eigen::Vector2d>(model).first(4), H));
}

TEST(PlanarPose, IppeOneSolutionMatchesTruthOnExactPoints) {
    std::mt19937 rng(62);
    const CameraModel cam = pose_camera();
    const auto model = target_points();
    for (int trial = 0; trial < 100; ++trial) {
        const Transform T = random_view_pose(rng, cam, 150.0, 1500.0, 70.0 * kDeg);
        std::vector<Eigen::Vector2d> xy;
        for (const auto& P : model) {
            const Eigen::Vector3d pc = T * P;
            xy.push_back(pc.head<2>() / pc.z());  // undistorted, exact
        }
        Transform a, b;
        ASSERT_TRUE(ippe_solutions(model, xy, a, b));
        for (const Transform* s : {&a, &b}) {
            EXPECT_LT((s->linear().transpose() * s->linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
                      1e-12);
            EXPECT_NEAR(s->linear().determinant(), 1.0, 1e-12);
        }
        const double ea = rotation_error(a.linear(), T.linear());
        const double eb = rotation_error(b.linear(), T.linear());
        const Transform& best = ea < eb ? a : b;
        EXPECT_LT(std::min(ea, eb), 1e-7) << "trial " << trial;
        EXPECT_LT((best.translation() - T.translation()).norm(), 1e-5 * T.translation().norm()) << "trial " << trial;
    }
}

TEST(PlanarPose, ExactProjectionsRecoverThePose) {
    std::mt19937 rng(63);
    const CameraModel cam = pose_camera();
    const auto model = target_points();
    PoseParams params;
    double worst_t = 0.0, worst_r = 0.0, worst_rms = 0.0;
    for (int trial = 0; trial < 200; ++trial) {
        const Transform T = random_view_pose(rng, cam, 150.0, 1500.0, 70.0 * kDeg);
        const auto px = project_all(cam, T, model);
        PlanarPose pose;
        ASSERT_TRUE(estimate_planar_pose(cam, model, px, params, pose)) << "trial " << trial;
        const double et = (pose.T_camera_target.translation() - T.translation()).norm();
        const double er = rotation_error(pose.T_camera_target.linear(), T.linear());
        EXPECT_LT(et, 1e-6) << "trial " << trial << " depth " << T.translation().z();
        EXPECT_LT(er, 1e-8) << "trial " << trial << " depth " << T.translation().z();
        EXPECT_LT(pose.rms_px, 1e-6) << "trial " << trial;
        EXPECT_NEAR(reprojection_rms(cam, model, px, pose.T_camera_target), pose.rms_px, 1e-9);
        worst_t = std::max(worst_t, et);
        worst_r = std::max(worst_r, er);
        worst_rms = std::max(worst_rms, pose.rms_px);
    }
    RecordProperty("worst_translation_mm", std::to_string(worst_t));
    RecordProperty("worst_rotation_rad", std::to_string(worst_r));
    RecordProperty("worst_rms_px", std::to_string(worst_rms));
}

TEST(PlanarPose, NoisyPointsAt500mm) {
    std::mt19937 rng(64);
    std::normal_distribution<double> n(0.0, 0.05);
    const CameraModel cam = pose_camera();
    const auto model = target_points();
    PoseParams params;
    for (int trial = 0; trial < 200; ++trial) {
        const Transform T = random_view_pose(rng, cam, 500.0, 500.0, 70.0 * kDeg);
        auto px = project_all(cam, T, model);
        for (auto& p : px) p += Eigen::Vector2d(n(rng), n(rng));
        PlanarPose pose;
        ASSERT_TRUE(estimate_planar_pose(cam, model, px, params, pose));
        EXPECT_LT((pose.T_camera_target.translation() - T.translation()).norm(), 2.0) << "trial " << trial;
        EXPECT_LT(pose.rms_px, 0.15) << "trial " << trial;
        EXPECT_LE(pose.rms_px, pose.alternative_rms_px) << "trial " << trial;
        EXPECT_GE(pose.ambiguity_ratio(), 1.0);
        // The chosen pose is the best of the two refined minima; the truth itself fits no better
        // than a least-squares optimum.
        EXPECT_LE(pose.rms_px, reprojection_rms(cam, model, px, T) + 1e-9);
    }
}

TEST(PlanarPose, DegenerateInputFails) {
    // Regression (returned true with a 31 px RMS pose before d6160d5).
    const CameraModel cam = pose_camera();
    const auto model = target_points();
    PoseParams params;
    PlanarPose pose;
    // Image points on a line through the principal point (straight also after undistortion).
    const std::vector<Eigen::Vector2d> line = {{100, 239.5}, {500, 239.5}, {400, 239.5}, {200, 239.5}, {300, 239.5}};
    EXPECT_FALSE(estimate_planar_pose(cam, model, line, params, pose));
    const std::vector<Eigen::Vector2d> diagonal = {
        {159.5, 119.5}, {479.5, 359.5}, {439.5, 329.5}, {199.5, 149.5}, {319.5, 239.5}};
    EXPECT_FALSE(estimate_planar_pose(cam, model, diagonal, params, pose));
    // The target seen exactly edge-on: the plane contains the camera centre, the image is a line.
    const Transform edge_on = make_transform(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                                             Eigen::Vector3d(0.0, 0.0, 500.0));
    const auto edge_px = project_all(cam, edge_on, model);
    for (const auto& p : edge_px) ASSERT_NEAR(p.y(), cam.cy, 1e-9);
    EXPECT_FALSE(estimate_planar_pose(cam, model, edge_px, params, pose));
    // All image points the same.
    const std::vector<Eigen::Vector2d> same(5, Eigen::Vector2d(320, 240));
    EXPECT_FALSE(estimate_planar_pose(cam, model, same, params, pose));
    // A collinear model.
    const std::vector<Eigen::Vector3d> model_line = {{-80, 0, 0}, {-40, 0, 0}, {0, 0, 0}, {40, 0, 0}, {80, 0, 0}};
    const std::vector<Eigen::Vector2d> pts = {{100, 200}, {200, 230}, {300, 240}, {400, 260}, {500, 300}};
    EXPECT_FALSE(estimate_planar_pose(cam, model_line, pts, params, pose));
    // Too few points and mismatched counts.
    EXPECT_FALSE(estimate_planar_pose(cam, std::span(model).first(3), std::span(pts).first(3), params, pose));
    EXPECT_FALSE(estimate_planar_pose(cam, model, std::span(pts).first(4), params, pose));
    // Points on a line of the distorted image away from the centre are not collinear once
    // undistorted, so a pose may exist; if one is returned its RMS must say how bad it is.
    const std::vector<Eigen::Vector2d> slanted = {{150, 100}, {450, 300}, {480, 320}, {120, 80}, {300, 200}};
    if (estimate_planar_pose(cam, model, slanted, params, pose)) {
        EXPECT_GT(pose.rms_px, 1.0);
        EXPECT_NEAR(reprojection_rms(cam, model, slanted, pose.T_camera_target), pose.rms_px, 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// Bilinear sampling

TEST(SampleBilinear, ExactAtIntegersLinearBetweenClampedAtBorders) {
    PaddedImage img(9, 7, 5, 255);
    std::mt19937 rng(71);
    std::uniform_int_distribution<int> v(0, 200);
    for (int y = 0; y < 7; ++y)
        for (int x = 0; x < 9; ++x) img.at(x, y) = static_cast<std::uint8_t>(v(rng));
    const ImageView view = img.view();
    for (int y = 0; y < 7; ++y)
        for (int x = 0; x < 9; ++x) EXPECT_EQ(sample_bilinear(view, x, y), float(img.at(x, y)));
    std::uniform_real_distribution<double> fu(0.0, 8.0), fv(0.0, 6.0);
    for (int i = 0; i < 500; ++i) {
        const double u = fu(rng), w = fv(rng);
        const int x0 = std::min(7, int(std::floor(u))), y0 = std::min(5, int(std::floor(w)));
        const double a = u - x0, b = w - y0;
        const double expected = (1 - a) * (1 - b) * img.at(x0, y0) + a * (1 - b) * img.at(x0 + 1, y0) +
                                (1 - a) * b * img.at(x0, y0 + 1) + a * b * img.at(x0 + 1, y0 + 1);
        EXPECT_NEAR(sample_bilinear(view, u, w), expected, 1e-3) << u << ", " << w;
    }
    // Clamped: outside the image the nearest border value (never the 255 padding).
    EXPECT_EQ(sample_bilinear(view, -3.0, 2.0), float(img.at(0, 2)));
    EXPECT_EQ(sample_bilinear(view, 8.0, 2.0), float(img.at(8, 2)));
    EXPECT_EQ(sample_bilinear(view, 8.7, 2.0), float(img.at(8, 2)));
    EXPECT_EQ(sample_bilinear(view, 4.0, -1.5), float(img.at(4, 0)));
    EXPECT_EQ(sample_bilinear(view, 4.0, 6.0), float(img.at(4, 6)));
    EXPECT_EQ(sample_bilinear(view, 4.0, 9.0), float(img.at(4, 6)));
    EXPECT_EQ(sample_bilinear(view, 100.0, 100.0), float(img.at(8, 6)));
    EXPECT_EQ(sample_bilinear(view, -100.0, -100.0), float(img.at(0, 0)));
    EXPECT_NEAR(sample_bilinear(view, 8.9, 2.5), 0.5 * (img.at(8, 2) + img.at(8, 3)), 1e-4);
}

TEST(SampleBilinear, ReproducesALinearRamp) {
    // f(x, y) = 3x + 5y + 7 is reproduced exactly at every real position inside the image.
    Image img(30, 20);
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < 30; ++x) img.at(x, y) = static_cast<std::uint8_t>(3 * x + 5 * y + 7);
    std::mt19937 rng(72);
    std::uniform_real_distribution<double> fu(0.0, 29.0), fv(0.0, 19.0);
    for (int i = 0; i < 500; ++i) {
        const double u = fu(rng), v = fv(rng);
        EXPECT_NEAR(sample_bilinear(img.view(), u, v), 3 * u + 5 * v + 7, 1e-3);
    }
}

TEST(CccSize, RadiusAndAreaAreTheOuterEllipsesEqualAreaCircle) {
    Ccc c;
    c.outer.semi_major = 8.0;
    c.outer.semi_minor = 2.0;
    EXPECT_DOUBLE_EQ(ring_radius_px(c), 4.0);
    EXPECT_DOUBLE_EQ(ring_area_px2(c), 16.0 * std::numbers::pi);
    c.outer.semi_major = c.outer.semi_minor = 6.5;  // a circle: its own radius
    EXPECT_DOUBLE_EQ(ring_radius_px(c), 6.5);
    EXPECT_NEAR(ring_area_px2(c), std::numbers::pi * std::pow(ring_radius_px(c), 2.0), 1e-12);
}

}  // namespace
}  // namespace teleaid
