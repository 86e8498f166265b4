// The five-point layout search (vision/target.hpp): the full search and the affine one that the
// small-target path uses must find the target's five among clutter, in model order, and agree
// on the best layout. The CCCs are exact projections of a far, tilted card (no image).
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/vision/ccc.hpp"
#include "teleaid/vision/target.hpp"

namespace teleaid {
namespace {

// A ring of outer radius `radius_px` centred at `at` (ideal coordinates), measured loosely as
// the small-target path measures its blobs.
Ccc ring_at(const Eigen::Vector2d& at, double radius_px) {
    Ccc c;
    c.centre_px = c.centroid_px = c.centre_ideal_px = at;
    c.outer.centre = c.inner.centre = at;
    c.outer.semi_major = c.outer.semi_minor = radius_px;
    c.inner.semi_major = c.inner.semi_minor = 0.5 * radius_px;
    c.from_symmetry = true;
    return c;
}

struct Scene {
    std::vector<Ccc> cccs;
    std::array<int, kTargetPoints> truth{};  // index of each model point in `cccs`
};

// The card at `depth_mm`, tilted by `tilt_deg` about a random axis in its plane and turned by a
// random angle in the image, its rings among `clutter` others of the same size.
Scene far_card_among_clutter(std::mt19937& rng, double depth_mm, double tilt_deg, int clutter) {
    const CameraModel camera;
    const TargetModel target;
    std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi), unit(0.0, 1.0);
    const double axis = angle(rng);
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(tilt_deg * std::numbers::pi / 180.0, Eigen::Vector3d(std::cos(axis), std::sin(axis), 0.0)))
            .toRotationMatrix();
    const Eigen::Vector3d t((unit(rng) - 0.5) * 0.3 * depth_mm, (unit(rng) - 0.5) * 0.2 * depth_mm, depth_mm);
    Scene s;
    std::vector<Ccc> rings;
    double radius_px = 0.0;
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector3d p = R * target.points_mm[i] + t;
        radius_px = camera.fx * target.ring_outer_radius_mm() / p.z();
        rings.push_back(ring_at(camera.project(p), radius_px));
    }
    std::vector<Ccc> others;
    std::uniform_real_distribution<double> x(10.0, camera.width - 10.0), y(10.0, camera.height - 10.0);
    std::uniform_real_distribution<double> size(0.8, 1.25);
    for (int k = 0; k < clutter; ++k) others.push_back(ring_at(Eigen::Vector2d(x(rng), y(rng)), radius_px * size(rng)));
    // Shuffled together, remembering where the five went.
    std::vector<int> order(static_cast<std::size_t>(kTargetPoints + clutter));
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    for (std::size_t slot = 0; slot < order.size(); ++slot) {
        const int from = order[slot];
        if (from < kTargetPoints) {
            s.truth[static_cast<std::size_t>(from)] = static_cast<int>(slot);
            s.cccs.push_back(rings[static_cast<std::size_t>(from)]);
        } else {
            s.cccs.push_back(others[static_cast<std::size_t>(from - kTargetPoints)]);
        }
    }
    return s;
}

TEST(TargetLayout, TheAffineSearchFindsAFarCardAmongClutterAsTheFullSearchDoes) {
    std::mt19937 rng(5);
    // The small-target path's loose tolerances (blob centres a pixel off).
    TargetParams loose;
    loose.p5_tolerance_rel = 0.7;
    loose.max_size_mismatch = 0.4;
    const TargetModel target;
    int trials = 0;
    for (const double depth_mm : {1500.0, 2200.0, 3000.0})
        for (const double tilt_deg : {0.0, 30.0, 55.0})
            for (int repeat = 0; repeat < 3; ++repeat) {
                const Scene s = far_card_among_clutter(rng, depth_mm, tilt_deg, 31);
                std::array<TargetMatch, 64> full{}, affine{};
                const int n_full = find_target_matches(s.cccs, target, loose, full);
                const int n_affine = find_affine_target_matches(s.cccs, target, loose, affine);
                ASSERT_GT(n_full, 0) << depth_mm << " mm, " << tilt_deg << "°";
                ASSERT_GT(n_affine, 0) << depth_mm << " mm, " << tilt_deg << "°";
                EXPECT_EQ(full[0].ccc, s.truth) << depth_mm << " mm, " << tilt_deg << "°";
                EXPECT_EQ(affine[0].ccc, s.truth) << depth_mm << " mm, " << tilt_deg << "°";
                EXPECT_DOUBLE_EQ(affine[0].score, full[0].score);
                // The affine search only leaves out; it never finds what the full one refuses.
                if (n_full < static_cast<int>(full.size())) {
                    EXPECT_LE(n_affine, n_full);
                }
                for (int m = 0; m < n_affine && n_full < static_cast<int>(full.size()); ++m) {
                    const bool in_full = std::any_of(full.begin(), full.begin() + n_full,
                                                     [&](const TargetMatch& f) { return f.ccc == affine[m].ccc; });
                    EXPECT_TRUE(in_full) << "layout " << m;
                }
                ++trials;
            }
    EXPECT_EQ(trials, 27);
}

TEST(TargetLayout, NoLayoutAmongFourRingsOrAMissingCorner) {
    std::mt19937 rng(9);
    const TargetModel target;
    TargetParams loose;
    loose.p5_tolerance_rel = 0.7;
    loose.max_size_mismatch = 0.4;
    Scene s = far_card_among_clutter(rng, 2000.0, 20.0, 0);
    // Without P3, no quadrilateral: neither search may make one up.
    s.cccs.erase(s.cccs.begin() + s.truth[2]);
    std::array<TargetMatch, 16> out{};
    EXPECT_EQ(find_target_matches(s.cccs, target, loose, out), 0);
    EXPECT_EQ(find_affine_target_matches(s.cccs, target, loose, out), 0);
}

}  // namespace
}  // namespace teleaid
