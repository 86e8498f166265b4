// Histogram and threshold (paper §4.5: "computed the histogram and thresholded the image").
//
// The paper used one global threshold; a card under uneven light needs a local one. teleaid
// thresholds per tile at the middle of the local grey range (like AprilTag 3), and where a
// tile's 3×3 neighbourhood lacks contrast — inside a near ring's black band, on the white card —
// it takes the threshold of the smallest coarser tile (2×, 4×, 8× the size) that has contrast.
// The minimum contrast follows the frame's noise so that sensor noise never becomes structure.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "teleaid/image/image.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

struct Histogram {
    std::array<std::uint32_t, 256> bins{};
    std::uint32_t total = 0;
};

// Histogram of a view (stride honoured).
void compute_histogram(ImageView image, Histogram& out);
// Otsu's threshold: pixels < value are dark. 0 when the histogram has a single level.
int otsu_threshold(const Histogram& histogram);

// Sensor noise σ (grey levels) from the median absolute second difference along every 8th row.
// Structure (edges) pulls the median very little; the cost is a pass over an eighth of the rows.
double estimate_noise_sigma(ImageView image);

// Per-tile thresholds with hysteresis. Scanning a row, a bright run turns dark at the first
// pixel < dark_below of its tile, and a dark run turns bright at the first pixel ≥ bright_from.
// Both 0 mark a tile with no contrast at any scale (all of it is bright).
struct TileThresholds {
    int tile_px = 0;
    int tiles_x = 0;
    int tiles_y = 0;
    const std::uint8_t* dark_below = nullptr;   // tiles_x × tiles_y, row-major; owned elsewhere
    const std::uint8_t* bright_from = nullptr;  // ≥ dark_below

    std::uint8_t low(int tx, int ty) const { return dark_below[ty * tiles_x + tx]; }
    std::uint8_t high(int tx, int ty) const { return bright_from[ty * tiles_x + tx]; }
};

// A single threshold for a whole region (a tracking window's own Otsu threshold).
struct UniformThreshold {
    std::uint8_t low = 0;
    std::uint8_t high = 0;
    TileThresholds tiles() const { return TileThresholds{1 << 20, 1, 1, &low, &high}; }
};

// Owns the tile pyramids; configure once for the largest image, then compute per frame with no
// allocation. Not thread-safe; one per vision thread.
class AdaptiveThreshold {
public:
    AdaptiveThreshold() = default;
    void configure(int max_width, int max_height, const ThresholdParams& params);
    void set_params(const ThresholdParams& params) { params_ = params; }
    const ThresholdParams& params() const { return params_; }

    // Computes the tile thresholds for `image`. The result borrows this object's storage and
    // is valid until the next compute().
    TileThresholds compute(ImageView image);
    // The minimum contrast used by the last compute() (after the noise rule), grey levels.
    int effective_min_contrast() const { return effective_min_contrast_; }
    double last_noise_sigma() const { return noise_sigma_; }

private:
    static constexpr int kLevels = 4;
    ThresholdParams params_;
    int max_tiles_x_ = 0, max_tiles_y_ = 0;
    std::array<std::vector<std::uint8_t>, kLevels> min_, max_;    // per level, raw tile extrema
    std::vector<std::uint8_t> dmin_, dmax_;                       // 3×3-dilated, one level
    std::array<std::vector<std::uint8_t>, kLevels> level_mid_;    // per level: 0 = no contrast
    std::array<std::vector<std::uint8_t>, kLevels> level_range_;  // dilated max − min
    std::array<std::vector<std::uint8_t>, kLevels> edge_;         // 1: a level-0 edge lies inside
    std::vector<std::uint8_t> low_, high_;
    std::vector<std::uint8_t> row_min_, row_max_;
    int effective_min_contrast_ = 0;
    double noise_sigma_ = 0.0;
};

namespace detail {

// Min and max of each t-pixel tile in the rows [y0, y0 + rows) of `image`: tx tiles, the last one
// narrower where the width is not a multiple of t. row_min and row_max are scratch of image.width
// bytes. tile_extrema takes the vector path where there is one; tile_extrema_scalar is the reference
// the tests compare it with.
void tile_extrema(ImageView image, int y0, int rows, int t, int tx, std::uint8_t* row_min, std::uint8_t* row_max,
                  std::uint8_t* out_min, std::uint8_t* out_max);
void tile_extrema_scalar(ImageView image, int y0, int rows, int t, int tx, std::uint8_t* row_min, std::uint8_t* row_max,
                         std::uint8_t* out_min, std::uint8_t* out_max);

}  // namespace detail

}  // namespace teleaid
