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

// How far along the P1–P2 side P5 may be from the model's place, as a fraction of the side.
constexpr double kP5AlongTolerance = 0.35;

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

// What every layout search shares: the model's corners, the checks of a quadrilateral with its
// P5 against the corners' homography and the rings' sizes, and the sorted list it fills.
class LayoutChecker {
public:
    LayoutChecker(std::span<const Ccc> cccs, const TargetModel& model, const TargetParams& params,
                  std::span<TargetMatch> out)
        : cccs_(cccs),
          P_(model.points_mm),
          params_(params),
          out_(out),
          corners_model_{P_[0].head<2>(), P_[1].head<2>(), P_[2].head<2>(), P_[3].head<2>()},
          // Where P5 sits between P1 and P2 in the model (0.5 for the default target).
          p5_t_model_((P_[4] - P_[0]).head<2>().dot((P_[1] - P_[0]).head<2>()) /
                      (P_[1] - P_[0]).head<2>().squaredNorm()),
          ring_area_mm2_(model.ring_outer_area_mm2()) {}

    const Eigen::Vector2d& centre(int i) const { return cccs_[static_cast<std::size_t>(i)].centre_ideal_px; }
    double radius(int i) const { return ring_radius_px(cccs_[static_cast<std::size_t>(i)]); }
    int count() const { return count_; }
    double p5_along() const { return p5_t_model_; }

    // P1 = a, P2 = b far enough apart for two rings between (165 mm apart, 20 mm wide).
    bool side_ok(int a, int b) const { return (centre(b) - centre(a)).norm() >= 2.0 * (radius(a) + radius(b)); }
    // P5 = m on the P1–P2 side, near where the model puts it.
    bool p5_on_side(int a, int b, int m) const {
        const Eigen::Vector2d ab = centre(b) - centre(a);
        const double len = ab.norm();
        const Eigen::Vector2d dir = ab / len;
        const Eigen::Vector2d am = centre(m) - centre(a);
        if (std::abs(am.dot(dir) / len - p5_t_model_) > kP5AlongTolerance) return false;
        return std::abs(cross2(dir, am)) <= params_.p5_tolerance_rel * radius(m) + 1.0;
    }
    // P3 = c below the P1–P2 side (the printed face towards the camera).
    bool below_side(int a, int b, int c) const { return cross2(centre(b) - centre(a), centre(c) - centre(a)) > 0.0; }

    // The whole quadrilateral a b c d with its P5 m; a match is kept in the sorted list.
    void consider(int a, int b, int c, int d, int m) {
        const std::array<Eigen::Vector2d, 4> q{centre(a), centre(b), centre(c), centre(d)};
        // Convex and clockwise in the image (y down): every turn the same sign.
        for (int k = 0; k < 4; ++k)
            if (cross2(q[(k + 1) % 4] - q[k], q[(k + 2) % 4] - q[(k + 1) % 4]) <= 0.0) return;
        Eigen::Matrix3d H;
        if (!homography_4pt(corners_model_, q, H)) return;
        const Eigen::Vector2d p5 = apply_homography(H, P_[4].head<2>());
        const double p5_err = (p5 - centre(m)).norm() / std::max(1.0, radius(m));
        if (p5_err > params_.p5_tolerance_rel) return;
        // Every ring's measured area against the homography's prediction.
        const std::array<int, kTargetPoints> idx{a, b, c, d, m};
        // Rings measured by point symmetry carry their blur in their size: all five alike, so
        // they must agree with each other (about their mean), not with the model's absolute
        // size (within twice the tolerance).
        std::array<double, kTargetPoints> scale{};
        bool all_symmetric = true;
        for (int k = 0; k < kTargetPoints; ++k) {
            const Ccc& r = cccs_[static_cast<std::size_t>(idx[k])];
            const double predicted = ring_area_mm2_ * area_scale(H, P_[k].head<2>());
            scale[k] = std::sqrt(ring_area_px2(r) / predicted);
            all_symmetric = all_symmetric && r.from_symmetry;
        }
        double mean_scale = 1.0;
        if (all_symmetric) {
            mean_scale = 0.0;
            for (double v : scale) mean_scale += v / kTargetPoints;
            if (std::abs(mean_scale - 1.0) > 2.0 * params_.max_size_mismatch) return;
        }
        double size_err = 0.0;
        for (int k = 0; k < kTargetPoints; ++k) {
            const double e = std::abs(scale[k] / mean_scale - 1.0);
            if (e > params_.max_size_mismatch) return;
            size_err = std::max(size_err, e);
        }
        TargetMatch match;
        match.ccc = idx;
        match.score = p5_err / params_.p5_tolerance_rel + size_err / params_.max_size_mismatch;
        insert_sorted(out_, count_, match);
    }

private:
    std::span<const Ccc> cccs_;
    const std::array<Eigen::Vector3d, kTargetPoints>& P_;
    const TargetParams& params_;
    std::span<TargetMatch> out_;
    std::array<Eigen::Vector2d, 4> corners_model_;
    double p5_t_model_;
    double ring_area_mm2_;
    int count_ = 0;
};

}  // namespace

int find_target_matches(std::span<const Ccc> cccs, const TargetModel& model, const TargetParams& params,
                        std::span<TargetMatch> out, const Deadline& deadline) {
    const int n = static_cast<int>(cccs.size());
    if (n < kTargetPoints || out.empty()) return 0;
    LayoutChecker check(cccs, model, params, out);
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
            if (b == a || !check.side_ok(a, b)) continue;
            for (int m = 0; m < n; ++m) {
                if (m == a || m == b || !check.p5_on_side(a, b, m)) continue;
                for (int c = 0; c < n; ++c) {
                    if (c == a || c == b || c == m) continue;
                    if (deadline.passed_every(64)) return check.count();
                    if (!check.below_side(a, b, c)) continue;
                    for (int d = 0; d < n; ++d)
                        if (d != a && d != b && d != m && d != c) check.consider(a, b, c, d, m);
                }
            }
        }
    return check.count();
}

int find_affine_target_matches(std::span<const Ccc> cccs, const TargetModel& model, const TargetParams& params,
                               std::span<TargetMatch> out, const Deadline& deadline) {
    const int n = static_cast<int>(cccs.size());
    if (n < kTargetPoints || out.empty()) return 0;
    if (n > kMaxAffineLayoutCccs) return find_target_matches(cccs, model, params, out, deadline);
    LayoutChecker check(cccs, model, params, out);
    const double side_over_radius = (model.points_mm[1] - model.points_mm[0]).norm() / model.ring_outer_radius_mm();
    // The CCCs by x, for the lookup of P4 where the parallelogram puts it.
    std::array<int, kMaxAffineLayoutCccs> by_x{};
    for (int i = 0; i < n; ++i) by_x[static_cast<std::size_t>(i)] = i;
    const auto first = by_x.begin(), last = by_x.begin() + n;
    std::sort(first, last, [&](int i, int j) { return check.centre(i).x() < check.centre(j).x(); });
    // Calls `f` on every CCC whose centre's x is in [lo, hi].
    auto each_in_x = [&](double lo, double hi, auto&& f) {
        auto it = std::lower_bound(first, last, lo, [&](int i, double x) { return check.centre(i).x() < x; });
        for (; it != last && check.centre(*it).x() <= hi; ++it) f(*it);
    };
    double max_radius = 0.0;
    for (int i = 0; i < n; ++i) max_radius = std::max(max_radius, check.radius(i));
    const double p5_off_side = params.p5_tolerance_rel * max_radius + 1.0;  // p5_on_side's widest
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
            if (b == a || !check.side_ok(a, b)) continue;
            const double len = (check.centre(b) - check.centre(a)).norm();
            // The side is never longer than the model's side over ring radius, unforeshortened
            // (a ring's major axis is not foreshortened either), allowing for perspective and
            // the rough size of a candidate.
            if (len > kAffineMaxSideGrowth * side_over_radius * std::max(check.radius(a), check.radius(b))) continue;
            // A far target's perspective moves P4 off the parallelogram by a fraction of a side
            // at most; the homography checks the rest.
            const double tolerance = kAffineCornerTolerance * len + 2.0;
            // P5 on the side, between the x of its nearest and farthest allowed places.
            const double x_a = check.centre(a).x(), dx = check.centre(b).x() - x_a;
            const double x_near = x_a + (check.p5_along() - kP5AlongTolerance) * dx,
                         x_far = x_a + (check.p5_along() + kP5AlongTolerance) * dx;
            bool expired = false;
            each_in_x(std::min(x_near, x_far) - p5_off_side, std::max(x_near, x_far) + p5_off_side, [&](int m) {
                if (expired || m == a || m == b || !check.p5_on_side(a, b, m)) return;
                for (int c = 0; c < n && !expired; ++c) {
                    if (c == a || c == b || c == m) continue;
                    if (deadline.passed_every(64)) expired = true;
                    if (expired || !check.below_side(a, b, c)) continue;
                    const Eigen::Vector2d p4 = check.centre(a) + check.centre(c) - check.centre(b);
                    each_in_x(p4.x() - tolerance, p4.x() + tolerance, [&](int d) {
                        if (d == a || d == b || d == m || d == c) return;
                        if ((check.centre(d) - p4).norm() <= tolerance) check.consider(a, b, c, d, m);
                    });
                }
            });
            if (expired) return check.count();
        }
    return check.count();
}

}  // namespace teleaid
