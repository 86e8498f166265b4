// The vector loops (SSE2 on x86-64, NEON on aarch64) against their scalar references: grey to
// packed pixels, the threshold's tile extrema and the row runs. Bit for bit, on random data, odd
// widths and tails, unaligned rows and strides, and the values where a compare can go wrong.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "teleaid/display/compositor.hpp"
#include "teleaid/image/simd.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/threshold.hpp"

namespace teleaid {
namespace {

// Values at the edges of unsigned and signed bytes (SSE2 compares bytes as signed after a bias).
constexpr std::uint8_t kEdgeValues[] = {0, 1, 2, 126, 127, 128, 129, 253, 254, 255};

std::uint8_t random_byte(std::mt19937& rng, bool edges) {
    if (edges) return kEdgeValues[std::uniform_int_distribution<std::size_t>(0, std::size(kEdgeValues) - 1)(rng)];
    return static_cast<std::uint8_t>(std::uniform_int_distribution<int>(0, 255)(rng));
}

TEST(SimdKernels, TheVectorPathsAreBuiltOnX8664AndAarch64) {
#if defined(__x86_64__)
    EXPECT_STREQ(kSimdInstructions, "sse2");
#elif defined(__aarch64__)
    EXPECT_STREQ(kSimdInstructions, "neon");
#else
    GTEST_SKIP() << "no vector path on this architecture";
#endif
    EXPECT_TRUE(GreyConverter(pixel_format_xrgb8888()).vectorised());
    EXPECT_TRUE(GreyConverter(pixel_format_xbgr8888()).vectorised());
    EXPECT_TRUE(GreyConverter(pixel_format_rgb565()).vectorised());
    EXPECT_FALSE(GreyConverter(pixel_format_rgb888()).vectorised());  // 3 bytes a pixel: the table
}

TEST(SimdKernels, GreyConversionMatchesTheTableForEveryLengthAndAlignment) {
    PixelFormat argb = pixel_format_xrgb8888();
    argb.transp = {24, 8};
    PixelFormat rgb555 = pixel_format_rgb565();
    rgb555.red = {10, 5};
    rgb555.green = {5, 5};
    rgb555.blue = {0, 5};
    PixelFormat bgr565 = pixel_format_rgb565();
    std::swap(bgr565.red, bgr565.blue);
    const std::vector<PixelFormat> formats = {
        pixel_format_rgb565(), rgb555, bgr565, pixel_format_xrgb8888(), pixel_format_xbgr8888(), argb,
        pixel_format_rgb888()};
    std::mt19937 rng(1301);
    std::vector<int> lengths;
    for (int n = 0; n <= 70; ++n) lengths.push_back(n);  // every tail of the 16-pixel loop, several times
    for (int k = 0; k < 30; ++k) lengths.push_back(std::uniform_int_distribution<int>(71, 2000)(rng));
    constexpr int kGuard = 64;  // bytes after the row that must stay as they were
    for (const PixelFormat& f : formats) {
        const GreyConverter conv(f);
        const int bpp = f.bytes_per_pixel;
        for (const int n : lengths) {
            const int in_offset = std::uniform_int_distribution<int>(0, 15)(rng);
            const int out_offset = std::uniform_int_distribution<int>(0, 15)(rng);
            const bool edges = n % 3 == 0;
            std::vector<std::uint8_t> grey(static_cast<std::size_t>(n) + 16);
            for (auto& g : grey) g = random_byte(rng, edges);
            const std::size_t out_bytes = static_cast<std::size_t>(n) * bpp + out_offset + kGuard;
            std::vector<std::uint8_t> a(out_bytes, 0xA5), b(out_bytes, 0xA5);
            conv.convert(grey.data() + in_offset, a.data() + out_offset, n);
            conv.convert_scalar(grey.data() + in_offset, b.data() + out_offset, n);
            ASSERT_EQ(a, b) << pixel_format_name(f) << " n " << n << " offsets " << in_offset << "/" << out_offset;
            for (int i = 0; i < n; ++i)  // the reference is the table
                ASSERT_EQ(load_pixel(b.data() + out_offset + static_cast<std::ptrdiff_t>(i) * bpp, bpp),
                          conv.lut(grey[in_offset + i]) & (bpp == 4 ? 0xFFFFFFFFu : (1u << (8 * bpp)) - 1u));
        }
        // All 256 grey levels in one row, whatever alignment.
        std::vector<std::uint8_t> all(256 + 1);
        for (int g = 0; g < 256; ++g) all[g + 1] = static_cast<std::uint8_t>(g);
        std::vector<std::uint8_t> a(256 * 4 + 1, 0), b(256 * 4 + 1, 0);
        conv.convert(all.data() + 1, a.data() + 1, 256);
        conv.convert_scalar(all.data() + 1, b.data() + 1, 256);
        EXPECT_EQ(a, b) << pixel_format_name(f);
    }
}

// Brute force: tile bx of a band holds columns [bx·t, min(width, bx·t + t)).
void brute_tile_extrema(ImageView image, int y0, int rows, int t, int tx, std::uint8_t* mn, std::uint8_t* mx) {
    for (int bx = 0; bx < tx; ++bx) {
        std::uint8_t lo = 255, hi = 0;
        for (int y = y0; y < y0 + rows; ++y)
            for (int x = bx * t; x < std::min(image.width, bx * t + t); ++x) {
                lo = std::min(lo, image.at(x, y));
                hi = std::max(hi, image.at(x, y));
            }
        mn[bx] = lo;
        mx[bx] = hi;
    }
}

TEST(SimdKernels, TileExtremaMatchTheScalarPathOnOddWidthsStridesAndBands) {
    std::mt19937 rng(1302);
    struct Case {
        int width, rows, t, extra_stride, offset;
        int pattern;  // 0 random, 1 edge values, 2 one 0 among 255s, 3 one 255 among 0s
    };
    std::vector<Case> cases;
    for (const int width : {1, 7, 8, 9, 15, 16, 17, 23, 24, 31, 32, 33, 47, 640})
        for (const int t : {8, 4, 16})
            for (int pattern = 0; pattern < 4; ++pattern) cases.push_back({width, 8, t, 0, 0, pattern});
    for (int k = 0; k < 600; ++k) {
        const int t = k % 5 == 0 ? std::uniform_int_distribution<int>(1, 20)(rng) : 8;
        cases.push_back({std::uniform_int_distribution<int>(1, 300)(rng), std::uniform_int_distribution<int>(1, t)(rng),
                         t, std::uniform_int_distribution<int>(0, 17)(rng),
                         std::uniform_int_distribution<int>(0, 15)(rng), k % 4});
    }
    for (const Case& c : cases) {
        const int stride = c.width + c.extra_stride;
        std::vector<std::uint8_t> pixels(static_cast<std::size_t>(stride) * c.rows + c.offset + 16);
        const std::uint8_t fill = c.pattern == 2 ? 255 : 0;
        for (auto& p : pixels) p = c.pattern < 2 ? random_byte(rng, c.pattern == 1) : fill;
        const ImageView image{pixels.data() + c.offset, c.width, c.rows, stride};
        if (c.pattern >= 2) {  // the one odd pixel: each lane of the reduction in turn
            const int x = std::uniform_int_distribution<int>(0, c.width - 1)(rng);
            const int y = std::uniform_int_distribution<int>(0, c.rows - 1)(rng);
            pixels[c.offset + static_cast<std::size_t>(y) * stride + x] = static_cast<std::uint8_t>(255 - fill);
        }
        const int tx = (c.width + c.t - 1) / c.t;
        std::vector<std::uint8_t> scratch_min(c.width), scratch_max(c.width);
        std::vector<std::uint8_t> vmin(tx + 4, 0x5A), vmax(tx + 4, 0x5A), smin(tx + 4, 0x5A), smax(tx + 4, 0x5A);
        std::vector<std::uint8_t> bmin(tx + 4, 0x5A), bmax(tx + 4, 0x5A);
        detail::tile_extrema(image, 0, c.rows, c.t, tx, scratch_min.data(), scratch_max.data(), vmin.data(),
                             vmax.data());
        detail::tile_extrema_scalar(image, 0, c.rows, c.t, tx, scratch_min.data(), scratch_max.data(), smin.data(),
                                    smax.data());
        brute_tile_extrema(image, 0, c.rows, c.t, tx, bmin.data(), bmax.data());
        const std::string what = "width " + std::to_string(c.width) + " rows " + std::to_string(c.rows) + " t " +
                                 std::to_string(c.t) + " stride " + std::to_string(stride) + " offset " +
                                 std::to_string(c.offset) + " pattern " + std::to_string(c.pattern);
        ASSERT_EQ(vmin, smin) << what;  // the 4 bytes after the last tile stay 0x5A too
        ASSERT_EQ(vmax, smax) << what;
        ASSERT_EQ(smin, bmin) << what;
        ASSERT_EQ(smax, bmax) << what;
    }
}

TEST(SimdKernels, TileExtremaOfABandStartingLowerDown) {
    // compute() calls it band by band: rows y0.. of a taller image, here a band ending early.
    std::mt19937 rng(1303);
    const int width = 77, height = 21, stride = 83;
    std::vector<std::uint8_t> pixels(static_cast<std::size_t>(stride) * height + 1);
    for (auto& p : pixels) p = random_byte(rng, false);
    const ImageView image{pixels.data() + 1, width, height, stride};
    const int tx = (width + 7) / 8;
    std::vector<std::uint8_t> s0(width), s1(width), vmin(tx), vmax(tx), bmin(tx), bmax(tx);
    for (const int y0 : {0, 8, 16}) {
        const int rows = std::min(8, height - y0);
        detail::tile_extrema(image, y0, rows, 8, tx, s0.data(), s1.data(), vmin.data(), vmax.data());
        brute_tile_extrema(image, y0, rows, 8, tx, bmin.data(), bmax.data());
        EXPECT_EQ(vmin, bmin) << "band at " << y0;
        EXPECT_EQ(vmax, bmax) << "band at " << y0;
    }
}

TEST(SimdKernels, RowRunsMatchTheScalarTriggerOnUnalignedRowsAndEdgeThresholds) {
    std::mt19937 rng(1304);
    std::vector<int> widths = {1, 2, 15, 16, 17, 63, 64, 65, 127, 128, 129, 191, 192, 193, 1920};
    for (int k = 0; k < 300; ++k) widths.push_back(std::uniform_int_distribution<int>(1, 700)(rng));
    int case_index = 0;
    for (const int width : widths) {
        const int mode = case_index++ % 4;
        // Each buffer starts at its own offset, so the three rows are unaligned to each other too.
        const int o_row = std::uniform_int_distribution<int>(0, 15)(rng);
        const int o_lo = std::uniform_int_distribution<int>(0, 15)(rng);
        const int o_hi = std::uniform_int_distribution<int>(0, 15)(rng);
        std::vector<std::uint8_t> row(width + 16), lo(width + 16), hi(width + 16);
        for (int x = 0; x < width; ++x) {
            std::uint8_t p = 0, l = 0, h = 0;
            switch (mode) {
                case 0:  // random values and bands
                    p = random_byte(rng, false);
                    l = random_byte(rng, false);
                    h = static_cast<std::uint8_t>(std::min(255, l + std::uniform_int_distribution<int>(0, 40)(rng)));
                    break;
                case 1:  // every value and threshold from the edges: 0, 127/128, 255
                    p = random_byte(rng, true);
                    l = random_byte(rng, true);
                    h = std::max(l, random_byte(rng, true));
                    break;
                case 2:  // pixels equal to a threshold: < lo is false at lo, ≥ hi true at hi
                    l = random_byte(rng, true);
                    h = std::max(l, random_byte(rng, true));
                    p = std::uniform_int_distribution<int>(0, 1)(rng) ? l : h;
                    break;
                default:  // the no-contrast tiles' 0/0 and the extreme band [1, 255)
                    l = h = 0;
                    if (x % 2) {
                        l = 1;
                        h = 255;
                    }
                    p = random_byte(rng, true);
                    break;
            }
            row[o_row + x] = p;
            lo[o_lo + x] = l;
            hi[o_hi + x] = h;
        }
        std::vector<teleaid::Run> a(width + 1), b(width + 1);
        const std::size_t na = runs_of_row(row.data() + o_row, lo.data() + o_lo, hi.data() + o_hi, width, 5, a.data());
        const std::size_t nb =
            runs_of_row_scalar(row.data() + o_row, lo.data() + o_lo, hi.data() + o_hi, width, 5, b.data());
        ASSERT_EQ(na, nb) << "width " << width << " mode " << mode;
        for (std::size_t k = 0; k < na; ++k) {
            ASSERT_EQ(a[k].x0, b[k].x0) << "width " << width << " mode " << mode << " run " << k;
            ASSERT_EQ(a[k].x1, b[k].x1) << "width " << width << " mode " << mode << " run " << k;
            ASSERT_EQ(a[k].dark, b[k].dark) << "width " << width << " mode " << mode << " run " << k;
            ASSERT_EQ(a[k].y, 5);
        }
        EXPECT_EQ(b[nb - 1].x1, width);
    }
}

TEST(SimdKernels, RowRunsFlipOnEveryPixelOfA64PixelBlock) {
    // Alternating 0 and 255 against [128, 128): a run per pixel, every bit of each mask set.
    for (const int width : {64, 65, 128, 200}) {
        std::vector<std::uint8_t> row(width), lo(width, 128), hi(width, 128);
        for (int x = 0; x < width; ++x) row[x] = x % 2 ? 255 : 0;
        std::vector<teleaid::Run> runs(width + 1);
        ASSERT_EQ(runs_of_row(row.data(), lo.data(), hi.data(), width, 0, runs.data()),
                  static_cast<std::size_t>(width));
        for (int x = 0; x < width; ++x) {
            EXPECT_EQ(runs[x].x0, x);
            EXPECT_EQ(runs[x].dark, x % 2 ? 0 : 1);
        }
    }
}

}  // namespace
}  // namespace teleaid
