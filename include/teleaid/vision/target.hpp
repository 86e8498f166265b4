// The five-point target (paper §4.2): among all CCCs in view (other CCCs and decoys included),
// the five of the model, in model order. P1, P5, P2 are collinear with P5 between (the side at
// the top when upright); P3 and P4 lie on the same side of that line, the quadrilateral
// P1 P2 P3 P4 is convex and clockwise in the image (the printed face looks at the camera); the
// corners' homography must put P5 where it was seen and give every ring its measured size.
// Anything that does not fit is refused: a wrong correspondence must never become a pose.
#pragma once

#include <array>
#include <span>

#include "teleaid/geometry/target_model.hpp"
#include "teleaid/vision/ccc.hpp"
#include "teleaid/vision/deadline.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

struct TargetMatch {
    std::array<int, kTargetPoints> ccc{};  // index into the CCC list, model order
    double score = 0.0;                    // lower is better (normalised misfit)
};

// Fills up to `out.size()` matches, best first; returns how many. Works on the CCCs' ideal
// (undistorted) centres, where straight lines stay straight. Stops searching once `deadline`
// has passed (the matches found by then are returned).
int find_target_matches(std::span<const Ccc> cccs, const TargetModel& model, const TargetParams& params,
                        std::span<TargetMatch> out, const Deadline& deadline = {});

// The same matches for a target whose image is nearly affine (small and far: the small-target
// path), found in about n³ log n instead of n⁵: P4 is looked for only within
// kAffineCornerTolerance of a side (+2 px) of where the parallelogram P1 P2 P3 puts it, and a
// side too long for its rings' size is passed over. More
// than kMaxAffineLayoutCccs CCCs: find_target_matches.
inline constexpr int kMaxAffineLayoutCccs = 256;
inline constexpr double kAffineCornerTolerance = 0.25;
// A P1–P2 side at most this many times the model's side over ring radius (perspective, and a
// candidate's size known only roughly).
inline constexpr double kAffineMaxSideGrowth = 2.0;
int find_affine_target_matches(std::span<const Ccc> cccs, const TargetModel& model, const TargetParams& params,
                               std::span<TargetMatch> out, const Deadline& deadline = {});

}  // namespace teleaid
