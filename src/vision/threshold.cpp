#include "teleaid/vision/threshold.hpp"

#include <algorithm>
#include <cmath>

#include "teleaid/image/simd.hpp"

namespace teleaid {

void compute_histogram(ImageView image, Histogram& out) {
    out.bins.fill(0);
    for (int y = 0; y < image.height; ++y) {
        const std::uint8_t* row = image.row(y);
        for (int x = 0; x < image.width; ++x) ++out.bins[row[x]];
    }
    out.total = static_cast<std::uint32_t>(image.width) * static_cast<std::uint32_t>(image.height);
}

int otsu_threshold(const Histogram& h) {
    if (h.total == 0) return 0;
    double sum_all = 0.0;
    for (int i = 0; i < 256; ++i) sum_all += static_cast<double>(i) * h.bins[i];
    double w0 = 0.0, sum0 = 0.0, best = -1.0;
    int best_t = 0;
    // Threshold t: dark = values < t.
    for (int t = 1; t < 256; ++t) {
        w0 += h.bins[t - 1];
        sum0 += static_cast<double>(t - 1) * h.bins[t - 1];
        const double w1 = h.total - w0;
        if (w0 == 0.0 || w1 == 0.0) continue;
        const double m0 = sum0 / w0, m1 = (sum_all - sum0) / w1;
        const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if (between > best) {
            best = between;
            best_t = t;
        }
    }
    if (best < 0.0) return 0;  // a single grey level: nothing to split
    // Centre the cut inside a gap of empty bins so a clean two-level image splits midway.
    int hi = best_t;
    while (hi < 255 && h.bins[hi] == 0) ++hi;
    return (best_t + hi + 1) / 2;
}

double estimate_noise_sigma(ImageView image) {
    std::array<std::uint32_t, 512> hist{};
    std::uint32_t n = 0;
    // Every 8th row and every 3rd pixel: ~13k samples at 640×480, plenty for a median.
    for (int y = 1; y < image.height - 1; y += 8) {
        const std::uint8_t* r = image.row(y);
        for (int x = 1; x + 1 < image.width; x += 3) {
            const int d = std::abs(int(r[x - 1]) - 2 * int(r[x]) + int(r[x + 1]));
            ++hist[std::min(d, 511)];
            ++n;
        }
    }
    if (n == 0) return 0.0;
    // Median by walking the histogram, with linear interpolation inside the median bin:
    // quantisation makes the raw median jump in whole grey levels.
    const double half = 0.5 * n;
    double acc = 0.0;
    for (int d = 0; d < 512; ++d) {
        if (acc + hist[d] >= half) {
            const double frac = hist[d] ? (half - acc) / hist[d] : 0.0;
            const double median = d == 0 ? frac * 0.5 : d - 0.5 + frac;
            // For Gaussian noise a − 2b + c has σ·√6, and median|N(0, s)| = 0.6745 s.
            return median / (0.6745 * std::sqrt(6.0));
        }
        acc += hist[d];
    }
    return 0.0;
}

void AdaptiveThreshold::configure(int max_width, int max_height, const ThresholdParams& params) {
    params_ = params;
    const int t = std::max(1, params.tile_px);
    max_tiles_x_ = (max_width + t - 1) / t;
    max_tiles_y_ = (max_height + t - 1) / t;
    for (int l = 0; l < kLevels; ++l) {
        const int tx = (max_tiles_x_ + (1 << l) - 1) >> l, ty = (max_tiles_y_ + (1 << l) - 1) >> l;
        min_[l].assign(static_cast<std::size_t>(tx) * ty, 0);
        max_[l].assign(static_cast<std::size_t>(tx) * ty, 0);
        level_mid_[l].assign(static_cast<std::size_t>(tx) * ty, 0);
        level_range_[l].assign(static_cast<std::size_t>(tx) * ty, 0);
        edge_[l].assign(static_cast<std::size_t>(tx) * ty, 0);
    }
    dmin_.assign(static_cast<std::size_t>(max_tiles_x_) * max_tiles_y_, 0);
    dmax_.assign(dmin_.size(), 0);
    low_.assign(dmin_.size(), 0);
    high_.assign(dmin_.size(), 0);
    row_min_.assign(static_cast<std::size_t>(max_width), 0);
    row_max_.assign(static_cast<std::size_t>(max_width), 0);
}

namespace {

// 3×3 dilation of min and max over a tiles grid (separable: rows, then columns), then the
// per-tile middle (0: no contrast) and range. With `own_min`, a tile whose own range holds at
// least half of its neighbourhood's takes its own minimum as the dark reference: a faint ring
// next to a darker panel then gets a threshold between ring and card, not between panel and
// card (which would cut the ring into pieces). With `edge` (coarse levels), a tile's window
// counts only if it holds a fine-level edge: a smooth light gradient across a coarse window is
// contrast, but not structure, and must not be sliced into false dark regions.
void threshold_level(const std::uint8_t* mn, const std::uint8_t* mx, const std::uint8_t* edge, int tx, int ty,
                     int min_contrast, bool own_min, std::uint8_t* hmin, std::uint8_t* hmax, std::uint8_t* mid,
                     std::uint8_t* range) {
    for (int y = 0; y < ty; ++y) {
        const std::uint8_t* a = mn + y * tx;
        const std::uint8_t* b = mx + y * tx;
        for (int x = 0; x < tx; ++x) {
            const int l = std::max(0, x - 1), r = std::min(tx - 1, x + 1);
            hmin[y * tx + x] = std::min({a[l], a[x], a[r]});
            hmax[y * tx + x] = std::max({b[l], b[x], b[r]});
        }
    }
    for (int y = 0; y < ty; ++y) {
        const int u = std::max(0, y - 1) * tx, d = std::min(ty - 1, y + 1) * tx, c = y * tx;
        for (int x = 0; x < tx; ++x) {
            int lo = std::min({hmin[u + x], hmin[c + x], hmin[d + x]});
            const int hi = std::max({hmax[u + x], hmax[c + x], hmax[d + x]});
            if (own_min) {
                const int own = mx[c + x] - mn[c + x];
                if (own >= min_contrast && 2 * own >= hi - lo) lo = mn[c + x];
            }
            bool structure = hi - lo >= min_contrast;
            if (structure && edge) {
                structure = false;
                for (int yy = std::max(0, y - 1); yy <= std::min(ty - 1, y + 1) && !structure; ++yy)
                    for (int xx = std::max(0, x - 1); xx <= std::min(tx - 1, x + 1) && !structure; ++xx)
                        structure = edge[yy * tx + xx] != 0;
            }
            mid[c + x] = structure ? static_cast<std::uint8_t>(std::max(1, (lo + hi + 1) / 2)) : 0;
            range[c + x] = static_cast<std::uint8_t>(hi - lo);
        }
    }
}

}  // namespace

namespace detail {

namespace {

// Tiles bx.. of the band, through the row buffers: column extrema first, then each tile's.
void tile_extrema_from(int bx, ImageView image, int y0, int rows, int t, int tx, std::uint8_t* row_min,
                       std::uint8_t* row_max, std::uint8_t* out_min, std::uint8_t* out_max) {
    if (bx >= tx) return;
    const int x_start = bx * t;
    std::copy(image.row(y0) + x_start, image.row(y0) + image.width, row_min + x_start);
    std::copy(image.row(y0) + x_start, image.row(y0) + image.width, row_max + x_start);
    for (int r = 1; r < rows; ++r) {
        const std::uint8_t* p = image.row(y0 + r);
        for (int x = x_start; x < image.width; ++x) {
            row_min[x] = std::min(row_min[x], p[x]);
            row_max[x] = std::max(row_max[x], p[x]);
        }
    }
    for (; bx < tx; ++bx) {
        const int x0 = bx * t, x1 = std::min(image.width, x0 + t);
        std::uint8_t lo = 255, hi = 0;
        for (int x = x0; x < x1; ++x) {
            lo = std::min(lo, row_min[x]);
            hi = std::max(hi, row_max[x]);
        }
        out_min[bx] = lo;
        out_max[bx] = hi;
    }
}

}  // namespace

void tile_extrema_scalar(ImageView image, int y0, int rows, int t, int tx, std::uint8_t* row_min, std::uint8_t* row_max,
                         std::uint8_t* out_min, std::uint8_t* out_max) {
    tile_extrema_from(0, image, y0, rows, t, tx, row_min, row_max, out_min, out_max);
}

// With SSE2 or NEON and 8-pixel tiles (the default), 16 columns at a time stay in registers down
// the band, and each 8-byte half is then reduced (SSE2: by shifts; NEON: across the lanes); the
// rest of the row, and other tile sizes, go through the row buffers.
void tile_extrema(ImageView image, int y0, int rows, int t, int tx, std::uint8_t* row_min, std::uint8_t* row_max,
                  std::uint8_t* out_min, std::uint8_t* out_max) {
    int bx = 0;
#if defined(TELEAID_SIMD_SSE2)
    if (t == 8) {
        for (; 8 * bx + 16 <= image.width; bx += 2) {
            const int x = 8 * bx;
            __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(image.row(y0) + x)), hi = lo;
            for (int r = 1; r < rows; ++r) {
                const __m128i p = _mm_loadu_si128(reinterpret_cast<const __m128i*>(image.row(y0 + r) + x));
                lo = _mm_min_epu8(lo, p);
                hi = _mm_max_epu8(hi, p);
            }
            for (int shift : {32, 16, 8}) {
                lo = _mm_min_epu8(lo, _mm_srli_epi64(lo, shift));
                hi = _mm_max_epu8(hi, _mm_srli_epi64(hi, shift));
            }
            out_min[bx] = static_cast<std::uint8_t>(_mm_cvtsi128_si32(lo) & 0xff);
            out_max[bx] = static_cast<std::uint8_t>(_mm_cvtsi128_si32(hi) & 0xff);
            out_min[bx + 1] = static_cast<std::uint8_t>(_mm_extract_epi16(lo, 4) & 0xff);
            out_max[bx + 1] = static_cast<std::uint8_t>(_mm_extract_epi16(hi, 4) & 0xff);
        }
    }
#elif defined(TELEAID_SIMD_NEON)
    if (t == 8) {
        for (; 8 * bx + 16 <= image.width; bx += 2) {
            const int x = 8 * bx;
            uint8x16_t lo = vld1q_u8(image.row(y0) + x), hi = lo;
            for (int r = 1; r < rows; ++r) {
                const uint8x16_t p = vld1q_u8(image.row(y0 + r) + x);
                lo = vminq_u8(lo, p);
                hi = vmaxq_u8(hi, p);
            }
            out_min[bx] = vminv_u8(vget_low_u8(lo));
            out_max[bx] = vmaxv_u8(vget_low_u8(hi));
            out_min[bx + 1] = vminv_u8(vget_high_u8(lo));
            out_max[bx + 1] = vmaxv_u8(vget_high_u8(hi));
        }
    }
#endif
    tile_extrema_from(bx, image, y0, rows, t, tx, row_min, row_max, out_min, out_max);
}

}  // namespace detail

TileThresholds AdaptiveThreshold::compute(ImageView image) {
    const int t = std::max(1, params_.tile_px);
    const int tx = (image.width + t - 1) / t, ty = (image.height + t - 1) / t;
    if (tx > max_tiles_x_ || ty > max_tiles_y_) configure(image.width, image.height, params_);

    noise_sigma_ = estimate_noise_sigma(image);
    effective_min_contrast_ =
        std::max(params_.min_contrast, static_cast<int>(std::lround(params_.noise_factor * noise_sigma_)));

    // Level 0 extrema.
    for (int by = 0; by < ty; ++by) {
        const int y0 = by * t, rows = std::min(image.height, y0 + t) - y0;
        detail::tile_extrema(image, y0, rows, t, tx, row_min_.data(), row_max_.data(), min_[0].data() + by * tx,
                             max_[0].data() + by * tx);
    }
    // Coarser levels from the finer ones.
    int ltx[kLevels], lty[kLevels];
    ltx[0] = tx;
    lty[0] = ty;
    for (int l = 1; l < kLevels; ++l) {
        ltx[l] = (ltx[l - 1] + 1) / 2;
        lty[l] = (lty[l - 1] + 1) / 2;
        for (int y = 0; y < lty[l]; ++y) {
            for (int x = 0; x < ltx[l]; ++x) {
                std::uint8_t lo = 255, hi = 0;
                for (int dy = 0; dy < 2; ++dy) {
                    const int yy = 2 * y + dy;
                    if (yy >= lty[l - 1]) continue;
                    for (int dx = 0; dx < 2; ++dx) {
                        const int xx = 2 * x + dx;
                        if (xx >= ltx[l - 1]) continue;
                        lo = std::min(lo, min_[l - 1][yy * ltx[l - 1] + xx]);
                        hi = std::max(hi, max_[l - 1][yy * ltx[l - 1] + xx]);
                    }
                }
                min_[l][y * ltx[l] + x] = lo;
                max_[l][y * ltx[l] + x] = hi;
            }
        }
    }
    // Level 0 decides where the fine edges are; each coarser level knows which of its tiles hold one.
    threshold_level(min_[0].data(), max_[0].data(), nullptr, ltx[0], lty[0], effective_min_contrast_, true,
                    dmin_.data(), dmax_.data(), level_mid_[0].data(), level_range_[0].data());
    for (int i = 0; i < ltx[0] * lty[0]; ++i) edge_[0][i] = level_mid_[0][i] != 0;
    for (int l = 1; l < kLevels; ++l) {
        for (int y = 0; y < lty[l]; ++y)
            for (int x = 0; x < ltx[l]; ++x) {
                std::uint8_t e = 0;
                for (int dy = 0; dy < 2; ++dy)
                    for (int dx = 0; dx < 2; ++dx) {
                        const int yy = 2 * y + dy, xx = 2 * x + dx;
                        if (yy < lty[l - 1] && xx < ltx[l - 1]) e |= edge_[l - 1][yy * ltx[l - 1] + xx];
                    }
                edge_[l][y * ltx[l] + x] = e;
            }
        threshold_level(min_[l].data(), max_[l].data(), edge_[l].data(), ltx[l], lty[l], effective_min_contrast_, false,
                        dmin_.data(), dmax_.data(), level_mid_[l].data(), level_range_[l].data());
    }
    // Each fine tile takes the finest level with contrast, and its hysteresis band.
    const int noise_delta = static_cast<int>(std::lround(params_.hysteresis_sigmas * noise_sigma_));
    const int fraction_q8 = static_cast<int>(std::lround(256.0 * params_.hysteresis_max_fraction));
    for (int y = 0; y < ty; ++y) {
        for (int x = 0; x < tx; ++x) {
            int mid = 0, range = 0;
            for (int l = 0; l < kLevels && mid == 0; ++l) {
                const int i = (y >> l) * ltx[l] + (x >> l);
                mid = level_mid_[l][i];
                range = level_range_[l][i];
            }
            if (mid == 0) {
                low_[y * tx + x] = high_[y * tx + x] = 0;
                continue;
            }
            const int delta = std::min(noise_delta, (range * fraction_q8 + 128) >> 8);
            const int m = mid + params_.threshold_offset;
            low_[y * tx + x] = static_cast<std::uint8_t>(std::clamp(m - delta, 1, 255));
            high_[y * tx + x] = static_cast<std::uint8_t>(std::clamp(m + delta, 1, 255));
        }
    }
    return TileThresholds{t, tx, ty, low_.data(), high_.data()};
}

}  // namespace teleaid
