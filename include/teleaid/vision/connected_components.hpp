// Connected components of both polarities in one pass, over runs (paper §4.5: "computed the
// connected regions"). Each row is cut into alternating dark/bright runs against the tile
// thresholds; runs of the same polarity that touch the previous row's are joined in a
// union-find whose parent and size sit side by side. Dark is 8-connected and bright
// 4-connected, so a dark ring always separates its hole from the card.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "teleaid/image/image.hpp"
#include "teleaid/vision/threshold.hpp"

namespace teleaid {

struct Run {
    std::uint16_t x0 = 0;  // first pixel
    std::uint16_t x1 = 0;  // one past the last pixel
    std::uint16_t y = 0;
    std::uint8_t dark = 0;
    std::uint32_t component = 0;  // index into components() after label()
};

struct Component {
    bool dark = false;
    std::int64_t area = 0;
    int x_min = 0, y_min = 0, x_max = 0, y_max = 0;  // inclusive bounding box
    // Raw moments: sums of x, y, x², xy, y² over the pixels.
    std::int64_t sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;

    Eigen::Vector2d centroid() const { return {double(sx) / double(area), double(sy) / double(area)}; }
    // Second central moments (covariance) of the pixel positions.
    Eigen::Matrix2d covariance() const;
    bool touches_border(int width, int height) const {
        return x_min == 0 || y_min == 0 || x_max == width - 1 || y_max == height - 1;
    }
};

// Adds the moments of b into a (the union of two pixel sets).
Component merge_moments(const Component& a, const Component& b);

// Owns the run, union-find and component arrays, sized for the largest image at configure();
// label() then allocates nothing. Not thread-safe.
class ConnectedComponents {
public:
    void configure(int max_width, int max_height);
    // configure() unless already configured for an image this large.
    void configure_at_least(int width, int height);
    // Labels `image` (coordinates are the view's own).
    void label(ImageView image, const TileThresholds& thresholds);

    std::span<const Component> components() const { return {components_.data(), component_count_}; }
    std::span<const Run> runs() const { return {runs_.data(), run_count_}; }
    // Index of the component holding pixel (x, y) of the last labelled image.
    std::uint32_t component_at(int x, int y) const;
    int width() const { return width_; }
    int height() const { return height_; }

private:
    struct UnionFindNode {
        std::uint32_t parent;
        std::uint32_t size;
    };
    std::uint32_t find(std::uint32_t i);
    void unite(std::uint32_t a, std::uint32_t b);

    std::vector<Run> runs_;
    std::vector<UnionFindNode> uf_;
    std::vector<std::uint32_t> row_start_;  // height + 1 entries into runs_
    std::vector<std::uint32_t> root_component_;
    std::vector<std::uint8_t> low_row_, high_row_;  // the thresholds expanded per pixel
    std::vector<Component> components_;
    std::size_t run_count_ = 0;
    std::size_t component_count_ = 0;
    int width_ = 0, height_ = 0;
};

// Writes the runs of one row and returns how many: scanning right, a bright run turns dark at
// the first pixel < lo[x] and a dark one bright at the first pixel ≥ hi[x] (per-pixel
// thresholds). Exposed for tests: the SIMD and scalar paths must agree.
std::size_t runs_of_row(const std::uint8_t* row, const std::uint8_t* lo, const std::uint8_t* hi, int width, int y,
                        Run* out);
std::size_t runs_of_row_scalar(const std::uint8_t* row, const std::uint8_t* lo, const std::uint8_t* hi, int width,
                               int y, Run* out);

}  // namespace teleaid
