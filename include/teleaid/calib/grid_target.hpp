// The calibration target (paper §4.4: "the image features are the centers of the circles"): CCCs
// on a regular square grid. Most circles share one ring ratio; a few markers have another, placed
// so that every q×q block of the grid, in any of its four rotations, is found at one place only.
// A view that shows one whole such block is then numbered without ambiguity, even when most of
// the grid is out of view; a view that shows none is refused, never guessed.
//
// Target frame: origin at the grid's centre, x along a row (columns increase), y along a column
// (rows increase), z = x × y away from the camera when the printed face looks at it — the pose
// target's convention (docs/DESIGN.md "Target"). Circle id = row · cols + col.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "teleaid/result.hpp"

namespace teleaid {

struct GridTarget {
    int rows = 7;
    int cols = 9;
    double pitch_mm = 20.0;
    // The common circle (what the pose target's ring_*_diameter_mm keys hold).
    double ring_outer_diameter_mm = 14.0;
    double ring_inner_diameter_mm = 7.0;
    // Per circle, in id order (rows · cols of each).
    std::vector<Eigen::Vector3d> points_mm;
    std::vector<double> outer_diameters_mm;
    std::vector<double> inner_diameters_mm;

    // Derived by finish_grid_target(): the distinct (outer / inner)² ratios, ascending, and each
    // circle's index into them.
    std::vector<double> kind_ratio_sq;
    std::vector<std::uint8_t> kind;
    // The smallest q for which every q×q block decodes uniquely (0: none does).
    int decode_block = 0;

    int size() const { return rows * cols; }
    int id(int row, int col) const { return row * cols + col; }
    // The nominal centre of (row, col) on the regular grid.
    Eigen::Vector3d nominal_point(int row, int col) const;
};

// A grid of `rows` × `cols` at `pitch_mm`, circles of outer diameter 0.7 pitch; ordinary ones
// with ratio 2 (inner 0.35 pitch), markers with ratio 3, placed by choose_marker_layout().
Result<GridTarget> make_grid_target(int rows, int cols, double pitch_mm);

// Marker positions (ids) for a rows × cols grid: a deterministic search for a small set that
// makes every block of the smallest possible size decode uniquely.
std::vector<int> choose_marker_layout(int rows, int cols);

// Fills kind_ratio_sq, kind and decode_block; checks sizes and that circles do not overlap.
Result<void> finish_grid_target(GridTarget& target);

// How many placements (rotation by a multiple of 90°, translation) put the observed lattice
// cells (a, b) with kinds (−1 = unknown) onto the grid with every cell inside it and every
// known kind equal to the target's. `placements` receives up to 8 of them as
// (rotation, col offset, row offset): target (col, row) = R^rotation (a, b) + offset, where
// R (a, b) = (−b, a).
struct LatticeCell {
    int a = 0, b = 0;
    int kind = -1;
};
struct Placement {
    int rotation = 0;
    int col = 0, row = 0;
    // Target (col, row) of an observed lattice cell.
    void apply(int a, int b, int& out_col, int& out_row) const;
};
int count_placements(const GridTarget& target, const std::vector<LatticeCell>& cells,
                     std::vector<Placement>* placements);

// target.toml: the [target] table in the pose target's keys (points_mm lists every circle,
// ring_outer_diameters_mm / ring_inner_diameters_mm every circle's rings) and a [grid] table
// (rows, cols, pitch_mm).
std::string grid_target_toml(const GridTarget& target);
Result<GridTarget> parse_grid_target(const std::string& toml_text, const std::string& name);
Result<GridTarget> load_grid_target(const std::string& path);

}  // namespace teleaid
