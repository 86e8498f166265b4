// The target's white card as a quadrilateral: a far target's rings are a few pixels across and
// barely darker than the card once blurred (issue 11), but the card itself, 10× their size, is
// bright against what lies around it. Its outline gives a pose guess for the five rings'
// joint fit (TargetRingsFitter), which alone decides: a white shape without the rings is refused
// there. The rings' threshold will not do for the card: it leaves a tile without contrast
// bright, and a flat background beside the card joins it. Here such a tile takes the threshold
// of the nearest tiles with contrast (the card's edge), so the background beyond the edge is
// dark. Pure: an image in, quadrilaterals out, in the caller's scratch.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/connected_components.hpp"

namespace teleaid {

struct CardQuad {
    // Clockwise in the image (y down), as the target's P1 P2 P3 P4; the first corner arbitrary.
    std::array<Eigen::Vector2d, 4> corners_px{};
    double area_px = 0.0;  // the quadrilateral's
    // Per side (corner i to i + 1), the edge's crossings it was fitted to, in ideal pixels
    // (f · undistorted normalized + c): what fit_card_pose fits.
    std::array<std::vector<Eigen::Vector2d>, 4> edge_ideal_px;
};

struct CardOutlineLimits {
    int tile_px = 16;
    // A tile's 3×3 neighbourhood (of 4×4 block means) holds an edge where its range is at least
    // this many grey levels and this many times the pixels' noise σ.
    double min_contrast = 20.0;
    double min_contrast_noise = 3.0;
    double min_area_px = 250.0;    // a smaller card's rings are under 3 px: nothing to fit
    double max_area_px = 20000.0;  // a larger card's rings (20 px and more) are thresholded
    double min_side_px = 8.0;
    // The component fills its quadrilateral (the rings' dark bands are holes in it, a few % of
    // the card) and the quadrilateral its convex hull (a card's shape, not a blob's).
    double min_fill = 0.75;
    double min_hull_in_quad = 0.85;
    // Boundary pixels farther than this from their side's line are the corners' rounding or a
    // neighbour touching the card, left out of the side's fit.
    double side_band_px = 1.5;
    // Side pairs within this ratio may be either of the card's (a steep tilt about the long axis).
    double sides_alike = 1.3;
};

// Scratch for find_card_quads, reused across frames.
struct CardOutlineScratch {
    std::vector<std::uint16_t> block_mean;  // 4×4 blocks
    std::vector<std::uint16_t> tile_min, tile_max;
    std::vector<std::int16_t> tile_threshold;  // −1 while not known
    std::vector<std::uint8_t> tile_low;
    std::vector<std::int32_t> stack;
    std::vector<std::uint8_t> half;  // the image halved, where the outline is labelled
    ConnectedComponents components;
    std::vector<std::uint8_t> mask;
    std::vector<Eigen::Vector2d> boundary, hull;
    std::vector<std::pair<double, std::int32_t>> order;
};

// Fills up to out.size() quadrilaterals of the bright regions of `image` that are shaped like a
// card seen whole (not touching the image border), largest first; returns how many. Each side is
// a least-squares line, in ideal (undistorted) pixels, through where the grey level crosses the
// middle between card and background along the side; the corners are the lines' intersections
// (in the distorted image, as the camera saw them).
int find_card_quads(ImageView image, const CameraModel& camera, double noise_sigma, const CardOutlineLimits& limits,
                    CardOutlineScratch& scratch, std::span<CardQuad> out);

// The pose of a card whose corners `card_mm` (on the target plane, in P1 P2 P3 P4's order) are
// quad's corners (shift + i) % 4: refined from `T` by Levenberg–Marquardt on the crossings' distances
// to the projected sides, so the long sides' many points hold the short sides' few (a
// rectangle of known shape). False when it does not converge or the target turns away.
// Its residuals and Jacobian, kept across calls (no allocation once they have grown).
struct CardPoseScratch {
    std::vector<double> r, rp, rm, trial;
    Eigen::MatrixXd J;
};
bool fit_card_pose(const CameraModel& camera, std::span<const Eigen::Vector3d, 4> card_mm, const CardQuad& quad,
                   int shift, CardPoseScratch& scratch, Transform& T);

// The largest-area quadrilateral whose corners are among `hull`'s vertices (convex, in order):
// indices into hull, in hull order. False when the hull has fewer than four vertices.
bool largest_inscribed_quad(std::span<const Eigen::Vector2d> hull, std::array<int, 4>& corners);

}  // namespace teleaid
