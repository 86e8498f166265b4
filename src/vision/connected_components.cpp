#include "teleaid/vision/connected_components.hpp"

#include <algorithm>
#include <cassert>

#include "teleaid/image/simd.hpp"

namespace teleaid {

Eigen::Matrix2d Component::covariance() const {
    const double n = double(area);
    const double mx = double(sx) / n, my = double(sy) / n;
    Eigen::Matrix2d c;
    c(0, 0) = double(sxx) / n - mx * mx;
    c(0, 1) = c(1, 0) = double(sxy) / n - mx * my;
    c(1, 1) = double(syy) / n - my * my;
    return c;
}

Component merge_moments(const Component& a, const Component& b) {
    Component m = a;
    m.area += b.area;
    m.sx += b.sx;
    m.sy += b.sy;
    m.sxx += b.sxx;
    m.sxy += b.sxy;
    m.syy += b.syy;
    m.x_min = std::min(a.x_min, b.x_min);
    m.y_min = std::min(a.y_min, b.y_min);
    m.x_max = std::max(a.x_max, b.x_max);
    m.y_max = std::max(a.y_max, b.y_max);
    return m;
}

void ConnectedComponents::configure(int max_width, int max_height) {
    const std::size_t max_runs = static_cast<std::size_t>(max_width) * static_cast<std::size_t>(max_height);
    runs_.resize(max_runs);
    uf_.resize(max_runs);
    root_component_.resize(max_runs);
    components_.resize(max_runs);
    row_start_.resize(static_cast<std::size_t>(max_height) + 1);
    low_row_.resize(static_cast<std::size_t>(max_width));
    high_row_.resize(static_cast<std::size_t>(max_width));
}

void ConnectedComponents::configure_at_least(int width, int height) {
    if (static_cast<std::size_t>(width) <= low_row_.size() && static_cast<std::size_t>(height) + 1 <= row_start_.size())
        return;
    configure(width, height);
}

std::uint32_t ConnectedComponents::find(std::uint32_t i) {
    while (uf_[i].parent != i) {
        uf_[i].parent = uf_[uf_[i].parent].parent;  // path halving
        i = uf_[i].parent;
    }
    return i;
}

void ConnectedComponents::unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (uf_[a].size < uf_[b].size) std::swap(a, b);
    uf_[b].parent = a;
    uf_[a].size += uf_[b].size;
}

namespace {

// The state a row starts in: by the middle of its first tile's band.
bool starts_dark(const std::uint8_t* row, const std::uint8_t* lo, const std::uint8_t* hi) {
    return row[0] < (int(lo[0]) + int(hi[0]) + 1) / 2;
}

}  // namespace

std::size_t runs_of_row_scalar(const std::uint8_t* row, const std::uint8_t* lo, const std::uint8_t* hi, int width,
                               int y, Run* out) {
    std::size_t n = 0;
    int start = 0;
    bool dark = starts_dark(row, lo, hi);
    for (int x = 1; x < width; ++x) {
        const bool flip = dark ? row[x] >= hi[x] : row[x] < lo[x];
        if (flip) {
            out[n++] = Run{std::uint16_t(start), std::uint16_t(x), std::uint16_t(y), std::uint8_t(dark), 0};
            start = x;
            dark = !dark;
        }
    }
    out[n++] = Run{std::uint16_t(start), std::uint16_t(width), std::uint16_t(y), std::uint8_t(dark), 0};
    return n;
}

std::size_t runs_of_row(const std::uint8_t* row, const std::uint8_t* lo, const std::uint8_t* hi, int width, int y,
                        Run* out) {
#if defined(TELEAID_SIMD_SSE2) || defined(TELEAID_SIMD_NEON)
    // Two bit masks 64 pixels at a time — "below the dark threshold" and "at or above the bright
    // one" — then the Schmitt trigger walks them with count-trailing-zeros: a bright run ends at
    // the next dark bit, a dark run at the next bright bit.
    std::size_t n = 0;
    int start = 0;
    bool dark = starts_dark(row, lo, hi);
#if defined(TELEAID_SIMD_SSE2)
    const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
#else
    // NEON has no movemask: each compare's 0xFF lanes keep their bit of the byte (lane i: 1 << i % 8),
    // and three pairwise adds sum every 8 lanes into one byte of the 64-bit mask.
    static constexpr std::uint8_t kBits[16] = {1, 2, 4, 8, 16, 32, 64, 128, 1, 2, 4, 8, 16, 32, 64, 128};
    const uint8x16_t bits = vld1q_u8(kBits);
    auto mask_of = [](const uint8x16_t(&v)[4]) {
        const uint8x16_t s = vpaddq_u8(vpaddq_u8(v[0], v[1]), vpaddq_u8(v[2], v[3]));
        return vgetq_lane_u64(vreinterpretq_u64_u8(vpaddq_u8(s, s)), 0);
    };
#endif
    for (int base = 0; base < width; base += 64) {
        const int count = std::min(64, width - base);
        std::uint64_t dark_bits = 0, bright_bits = 0;
        if (count == 64) {
#if defined(TELEAID_SIMD_SSE2)
            for (int k = 0; k < 4; ++k) {
                const int o = base + 16 * k;
                // Unsigned compares via signed ones on values shifted by 0x80.
                const __m128i p = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row + o)), bias);
                const __m128i l = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + o)), bias);
                const __m128i h = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + o)), bias);
                const int below = _mm_movemask_epi8(_mm_cmplt_epi8(p, l));
                const int not_above = _mm_movemask_epi8(_mm_cmplt_epi8(p, h));
                dark_bits |= std::uint64_t(static_cast<std::uint16_t>(below)) << (16 * k);
                bright_bits |= std::uint64_t(static_cast<std::uint16_t>(~not_above)) << (16 * k);
            }
#else
            uint8x16_t d[4], b[4];
            for (int k = 0; k < 4; ++k) {
                const int o = base + 16 * k;
                const uint8x16_t p = vld1q_u8(row + o);
                d[k] = vandq_u8(vcltq_u8(p, vld1q_u8(lo + o)), bits);
                b[k] = vandq_u8(vcgeq_u8(p, vld1q_u8(hi + o)), bits);
            }
            dark_bits = mask_of(d);
            bright_bits = mask_of(b);
#endif
        } else {
            for (int i = 0; i < count; ++i) {
                const int x = base + i;
                if (row[x] < lo[x]) dark_bits |= std::uint64_t(1) << i;
                if (row[x] >= hi[x]) bright_bits |= std::uint64_t(1) << i;
            }
        }
        if (base == 0) {  // pixel 0 only sets the starting state
            dark_bits &= ~std::uint64_t(1);
            bright_bits &= ~std::uint64_t(1);
        }
        int pos = 0;
        while (pos < count) {
            const std::uint64_t m = (dark ? bright_bits : dark_bits) & (~std::uint64_t(0) << pos);
            if (!m) break;
            const int i = __builtin_ctzll(m);
            const int x = base + i;
            out[n++] = Run{std::uint16_t(start), std::uint16_t(x), std::uint16_t(y), std::uint8_t(dark), 0};
            start = x;
            dark = !dark;
            pos = i + 1;
        }
    }
    out[n++] = Run{std::uint16_t(start), std::uint16_t(width), std::uint16_t(y), std::uint8_t(dark), 0};
    return n;
#else
    return runs_of_row_scalar(row, lo, hi, width, y, out);
#endif
}

void ConnectedComponents::label(ImageView image, const TileThresholds& thresholds) {
    const std::size_t needed = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
    if (needed > runs_.size() || row_start_.size() < static_cast<std::size_t>(image.height) + 1 ||
        low_row_.size() < static_cast<std::size_t>(image.width))
        configure(image.width, image.height);
    width_ = image.width;
    height_ = image.height;

    // 1. Runs, row by row, each joined to the touching runs of the row above.
    std::size_t n = 0;
    int expanded_tile_row = -1;
    for (int y = 0; y < image.height; ++y) {
        row_start_[y] = static_cast<std::uint32_t>(n);
        const int tile_row = std::min(y / thresholds.tile_px, thresholds.tiles_y - 1);
        if (tile_row != expanded_tile_row) {  // per-pixel thresholds, once per band of tile rows
            for (int x = 0, tx = 0; x < image.width; x += thresholds.tile_px, ++tx) {
                const int end = std::min(image.width, x + thresholds.tile_px);
                std::fill(low_row_.begin() + x, low_row_.begin() + end, thresholds.low(tx, tile_row));
                std::fill(high_row_.begin() + x, high_row_.begin() + end, thresholds.high(tx, tile_row));
            }
            expanded_tile_row = tile_row;
        }
        const std::size_t count =
            runs_of_row(image.row(y), low_row_.data(), high_row_.data(), image.width, y, runs_.data() + n);
        for (std::size_t i = n; i < n + count; ++i) {
            uf_[i] = UnionFindNode{static_cast<std::uint32_t>(i), 1};
            root_component_[i] = UINT32_MAX;
        }
        if (y > 0) {
            std::size_t p = row_start_[y - 1];
            const std::size_t p_end = n;
            for (std::size_t c = n; c < n + count; ++c) {
                const Run& cr = runs_[c];
                // Skip runs above that end before this one could touch it even diagonally.
                while (p < p_end && runs_[p].x1 < cr.x0) ++p;
                for (std::size_t q = p; q < p_end && runs_[q].x0 <= cr.x1; ++q) {
                    const Run& pr = runs_[q];
                    if (pr.dark != cr.dark) continue;
                    // 8-connected dark runs touch diagonally; 4-connected bright ones must overlap.
                    const bool touch = cr.dark ? true : (pr.x0 < cr.x1 && cr.x0 < pr.x1);
                    if (touch) unite(static_cast<std::uint32_t>(q), static_cast<std::uint32_t>(c));
                }
            }
        }
        n += count;
    }
    row_start_[image.height] = static_cast<std::uint32_t>(n);
    run_count_ = n;

    // 2. One component per root, with its moments accumulated run by run.
    std::size_t m = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t root = find(static_cast<std::uint32_t>(i));
        Run& r = runs_[i];
        std::uint32_t ci = root_component_[root];
        if (ci == UINT32_MAX) {
            ci = static_cast<std::uint32_t>(m++);
            root_component_[root] = ci;
            Component& c = components_[ci];
            c = Component{};
            c.dark = r.dark != 0;
            c.x_min = r.x0;
            c.x_max = r.x1 - 1;
            c.y_min = c.y_max = r.y;
        }
        r.component = ci;
        Component& c = components_[ci];
        const std::int64_t x0 = r.x0, len = r.x1 - r.x0, y = r.y;
        const std::int64_t sum_x = (len * (2 * x0 + len - 1)) / 2;
        const std::int64_t last = r.x1 - 1, first = x0 - 1;
        const std::int64_t sum_xx = (last * (last + 1) * (2 * last + 1) - first * (first + 1) * (2 * first + 1)) / 6;
        c.area += len;
        c.sx += sum_x;
        c.sy += len * y;
        c.sxx += sum_xx;
        c.sxy += sum_x * y;
        c.syy += len * y * y;
        c.x_min = std::min<int>(c.x_min, r.x0);
        c.x_max = std::max<int>(c.x_max, r.x1 - 1);
        c.y_max = std::max<int>(c.y_max, r.y);
    }
    component_count_ = m;
}

std::uint32_t ConnectedComponents::component_at(int x, int y) const {
    assert(y >= 0 && y < height_ && x >= 0 && x < width_);
    const Run* first = runs_.data() + row_start_[y];
    const Run* last = runs_.data() + row_start_[y + 1];
    const Run* it = std::upper_bound(first, last, x, [](int v, const Run& r) { return v < r.x0; });
    return (it - 1)->component;
}

}  // namespace teleaid
