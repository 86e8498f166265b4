#include "teleaid/vision/target.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "teleaid/geometry/homography.hpp"

namespace teleaid {

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// |det| of the homography's Jacobian at p: the local area magnification.
double area_scale(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
    const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
    const double w = q.z();
    Eigen::Matrix2d J;
    J(0, 0) = (H(0, 0) * w - q.x() * H(2, 0)) / (w * w);
    J(0, 1) = (H(0, 1) * w - q.x() * H(2, 1)) / (w * w);
    J(1, 0) = (H(1, 0) * w - q.y() * H(2, 0)) / (w * w);
    J(1, 1) = (H(1, 1) * w - q.y() * H(2, 1)) / (w * w);
    return std::abs(J.determinant());
}

void insert_sorted(std::span<TargetMatch> out, int& count, const TargetMatch& m) {
    int pos = count < static_cast<int>(out.size()) ? count : static_cast<int>(out.size()) - 1;
    if (count == static_cast<int>(out.size()) && m.score >= out[pos].score) return;
    while (pos > 0 && out[pos - 1].score > m.score) {
        out[pos] = out[pos - 1];
        --pos;
    }
    out[pos] = m;
    count = std::min(count + 1, static_cast<int>(out.size()));
}

}  // namespace

int find_target_matches(std::span<const Ccc> cccs, const TargetModel& model, const TargetParams& params,
                        std::span<TargetMatch> out, const Deadline& deadline) {
    const int n = static_cast<int>(cccs.size());
    if (n < kTargetPoints || out.empty()) return 0;
    const auto& P = model.points_mm;
    const std::array<Eigen::Vector2d, 4> corners_model{P[0].head<2>(), P[1].head<2>(), P[2].head<2>(), P[3].head<2>()};
    // Where P5 sits between P1 and P2 in the model (0.5 for the default target).
    const double p5_t_model =
        (P[4] - P[0]).head<2>().dot((P[1] - P[0]).head<2>()) / (P[1] - P[0]).head<2>().squaredNorm();
    const double ring_area_mm2 = model.ring_outer_area_mm2();
    int count = 0;
    auto centre = [&](int i) -> const Eigen::Vector2d& { return cccs[i].centre_ideal_px; };
    auto radius = [&](int i) { return ring_radius_px(cccs[i]); };

    for (int a = 0; a < n; ++a) {
        for (int b = 0; b < n; ++b) {
            if (b == a) continue;
            const Eigen::Vector2d ab = centre(b) - centre(a);
            const double len = ab.norm();
            if (len < 2.0 * (radius(a) + radius(b))) continue;  // rings 165 mm apart, 20 mm wide
            const Eigen::Vector2d dir = ab / len;
            for (int m = 0; m < n; ++m) {
                if (m == a || m == b) continue;
                const Eigen::Vector2d am = centre(m) - centre(a);
                const double t = am.dot(dir) / len;
                if (std::abs(t - p5_t_model) > 0.35) continue;
                if (std::abs(cross2(dir, am)) > params.p5_tolerance_rel * radius(m) + 1.0) continue;
                for (int c = 0; c < n; ++c) {
                    if (c == a || c == b || c == m) continue;
                    if (deadline.passed_every(64)) return count;
                    if (cross2(ab, centre(c) - centre(a)) <= 0.0) continue;  // P3 below the P1–P2 side
                    for (int d = 0; d < n; ++d) {
                        if (d == a || d == b || d == m || d == c) continue;
                        const std::array<Eigen::Vector2d, 4> q{centre(a), centre(b), centre(c), centre(d)};
                        // Convex and clockwise in the image (y down): every turn the same sign.
                        bool convex = true;
                        for (int k = 0; k < 4 && convex; ++k)
                            convex = cross2(q[(k + 1) % 4] - q[k], q[(k + 2) % 4] - q[(k + 1) % 4]) > 0.0;
                        if (!convex) continue;
                        Eigen::Matrix3d H;
                        if (!homography_4pt(corners_model, q, H)) continue;
                        const Eigen::Vector2d p5 = apply_homography(H, P[4].head<2>());
                        const double p5_err = (p5 - centre(m)).norm() / std::max(1.0, radius(m));
                        if (p5_err > params.p5_tolerance_rel) continue;
                        // Every ring's measured area against the homography's prediction.
                        const std::array<int, kTargetPoints> idx{a, b, c, d, m};
                        double size_err = 0.0;
                        bool sizes_ok = true;
                        // Rings measured by point symmetry carry their blur in their size: all
                        // five alike, so they must agree with each other (about their mean),
                        // not with the model's absolute size (within twice the tolerance).
                        std::array<double, kTargetPoints> scale{};
                        bool all_symmetric = true;
                        for (int k = 0; k < kTargetPoints; ++k) {
                            const Ccc& r = cccs[idx[k]];
                            const double predicted = ring_area_mm2 * area_scale(H, P[k].head<2>());
                            const double measured = ring_area_px2(r);
                            scale[k] = std::sqrt(measured / predicted);
                            all_symmetric = all_symmetric && r.from_symmetry;
                        }
                        double mean_scale = 1.0;
                        if (all_symmetric) {
                            mean_scale = 0.0;
                            for (double v : scale) mean_scale += v / kTargetPoints;
                            if (std::abs(mean_scale - 1.0) > 2.0 * params.max_size_mismatch) continue;
                        }
                        for (int k = 0; k < kTargetPoints && sizes_ok; ++k) {
                            const double e = std::abs(scale[k] / mean_scale - 1.0);
                            sizes_ok = e <= params.max_size_mismatch;
                            size_err = std::max(size_err, e);
                        }
                        if (!sizes_ok) continue;
                        TargetMatch match;
                        match.ccc = idx;
                        match.score = p5_err / params.p5_tolerance_rel + size_err / params.max_size_mismatch;
                        insert_sorted(out, count, match);
                    }
                }
            }
        }
    }
    return count;
}

}  // namespace teleaid
