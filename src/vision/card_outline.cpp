#include "teleaid/vision/card_outline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace teleaid {

namespace {

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Twice the signed area; positive for clockwise in the image (y down), as P1 P2 P3 P4.
double signed_area2(std::span<const Eigen::Vector2d> p) {
    double s = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Eigen::Vector2d& a = p[i];
        const Eigen::Vector2d& b = p[(i + 1) % p.size()];
        s += a.x() * b.y() - b.x() * a.y();
    }
    return s;
}

// Andrew's monotone chain; `points` is sorted in place (their order is not needed after). The hull comes out clockwise in the
// image (positive signed_area2), without collinear vertices.
void convex_hull(std::vector<Eigen::Vector2d>& points, std::vector<Eigen::Vector2d>& hull) {
    std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
        return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
    });
    hull.assign(2 * points.size(), Eigen::Vector2d::Zero());
    std::size_t k = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
        hull[k++] = points[i];
    }
    for (std::size_t i = points.size() - 1, t = k + 1; i > 0; --i) {
        while (k >= t && cross(hull[k - 2], hull[k - 1], points[i - 1]) <= 0.0) --k;
        hull[k++] = points[i - 1];
    }
    hull.resize(k > 1 ? k - 1 : k);
    if (signed_area2(hull) < 0.0) std::reverse(hull.begin(), hull.end());
}

struct Line {
    Eigen::Vector2d normal;  // unit, pointing out of the card
    double offset = 0.0;     // normal · x = offset on the line
};

// The total-least-squares line through the points within `keep` of `around` that `use` takes,
// its normal on around's side; false with fewer than four.
template <class Use>
bool fit_line_near(std::span<const Eigen::Vector2d> points, const Line& around, double keep, Use use, Line& out) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    int count = 0;
    for (const Eigen::Vector2d& p : points) {
        if (!use(p) || std::abs(around.normal.dot(p) - around.offset) > keep) continue;
        mean += p;
        scatter += p * p.transpose();
        ++count;
    }
    if (count < 4) return false;
    mean /= count;
    scatter = scatter / count - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
    Eigen::Vector2d normal = eig.eigenvectors().col(0);
    if (normal.dot(around.normal) < 0.0) normal = -normal;
    out = {normal, normal.dot(mean)};
    return true;
}

// The total-least-squares line through the boundary pixels along side a→b (within `band` of it,
// away from its corners), moved out to where the threshold crossed between pixel centres. Where
// too few are near it (a ragged stretch at the card's dim end), the line through a and b, for
// refine_side to correct from the grey image.
void fit_side(std::span<const Eigen::Vector2d> boundary, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
              const Eigen::Vector2d& inside, double band, Line& out) {
    const Eigen::Vector2d d = (b - a).normalized();
    Eigen::Vector2d n(d.y(), -d.x());
    if (n.dot(inside - a) > 0.0) n = -n;
    const double length = (b - a).norm();
    Line line{n, n.dot(a)};
    const auto middle = [&](const Eigen::Vector2d& p) {  // away from the corners' rounding
        const double along = d.dot(p - a);
        return along >= 0.15 * length && along <= 0.85 * length;
    };
    out = line;
    for (const double keep : {band, 0.8})
        if (!fit_line_near(boundary, line, keep, middle, line)) return;
    // The outermost bright pixels' centres lie, on average, half a pixel's extent along the
    // normal inside the crossing.
    line.offset += 0.5 * std::max(std::abs(line.normal.x()), std::abs(line.normal.y()));
    out = line;
}

constexpr double kSaturatedGrey = 250.0;  // a median this high is clipped at 255

double bilinear(ImageView image, double x, double y) {
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    const std::uint8_t* r0 = image.row(y0) + x0;
    const std::uint8_t* r1 = image.row(y0 + 1) + x0;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

// The side moved to where the grey image crosses the middle of the card's level and the
// background's, along its normal at each pixel of its middle: the threshold's boundary is only
// as good as the tile's threshold, which under a light ramp is not the edge's own middle.
// With `camera`, the crossings are fitted in ideal (undistorted) pixels, where the card's edges
// are straight: `line` comes in distorted pixels and goes out in ideal ones. Without, both are
// distorted (a first pass, to centre the samples on the edge).
// Only the stretches of the side that no ring comes near are sampled (TargetModel's default
// card: a corner ring spans 8–28 mm from each corner, 2–3 px inside the edge at these sizes, and
// P5 the middle of a long side). `long_side`: the side's pair is the longer; `alike`: the pairs
// are too alike to tell, and only what is free on either is used.
bool refine_side(ImageView image, const CameraModel* camera, double min_step, bool long_side, bool alike, Line& line,
                 const Eigen::Vector2d& a, const Eigen::Vector2d& b, std::vector<Eigen::Vector2d>& crossings) {
    // The first pass starts from the threshold's outline, which a light ramp leaves ragged
    // at the card's dim end: it looks farther.
    constexpr double kFirstReach = 6.0, kReach = 4.0, kStep = 0.5;
    constexpr int kMaxSamples = static_cast<int>(2 * kFirstReach / kStep) + 1;
    const double reach = camera ? kReach : kFirstReach;
    const int samples = static_cast<int>(2 * reach / kStep) + 1;
    const Eigen::Vector2d n = line.normal, d(-n.y(), n.x());
    const Eigen::Vector2d a_on = a - (n.dot(a) - line.offset) * n;
    const double length = d.dot(b - a);
    const double sign = length < 0.0 ? -1.0 : 1.0;
    crossings.clear();
    const int steps = static_cast<int>(std::floor(std::abs(length)));
    for (int step = 0; step <= steps; ++step) {
        const double s = step, f = s / std::abs(length);
        const bool free_long = (f > 0.15 && f < 0.44) || (f > 0.56 && f < 0.85), free_short = f > 0.3 && f < 0.7;
        if (!(alike ? free_long && free_short : long_side ? free_long : free_short)) continue;
        const Eigen::Vector2d p = a_on + sign * s * d;
        const Eigen::Vector2d lo = p - reach * n, hi = p + reach * n;
        if (std::min(lo.x(), hi.x()) < 0.0 || std::min(lo.y(), hi.y()) < 0.0 ||
            std::max(lo.x(), hi.x()) > image.width - 2.0 || std::max(lo.y(), hi.y()) > image.height - 2.0)
            continue;
        std::array<double, kMaxSamples> v{};
        for (int i = 0; i < samples; ++i) {
            const Eigen::Vector2d q = p + (-reach + kStep * i) * n;
            v[static_cast<std::size_t>(i)] = bilinear(image, q.x(), q.y());
        }
        // The levels a few pixels in and out (medians: a corner ring's band may reach in).
        std::array<double, 6> in{}, out{};
        for (int i = 0; i < 6; ++i) {
            in[static_cast<std::size_t>(i)] = v[static_cast<std::size_t>(i)];
            out[static_cast<std::size_t>(i)] = v[static_cast<std::size_t>(samples - 1 - i)];
        }
        std::nth_element(in.begin(), in.begin() + 3, in.end());
        std::nth_element(out.begin(), out.begin() + 3, out.end());
        const double inner = in[3], outer = out[3];
        // A saturated card hides its edge's middle (the crossing would move out).
        if (inner - outer < min_step || inner >= kSaturatedGrey) continue;
        const double mid = 0.5 * (inner + outer);
        // The last crossing of the middle going out: noise may cross it more than once.
        for (int i = samples - 1; i > 0; --i) {
            const double u = v[static_cast<std::size_t>(i - 1)], w = v[static_cast<std::size_t>(i)];
            if (u >= mid && w < mid) {
                const double t = -reach + kStep * (i - 1 + (u - mid) / (u - w));
                Eigen::Vector2d xy;
                if (!camera)
                    crossings.push_back(p + t * n);
                else if (camera->normalized_from_pixel(p + t * n, xy))
                    crossings.emplace_back(camera->fx * xy.x() + camera->cx, camera->fy * xy.y() + camera->cy);
                break;
            }
        }
    }
    if (crossings.size() < 4) return false;
    Line fitted = line;
    for (const double keep : {1e9, 1.5, 0.7})
        if (!fit_line_near(
                crossings, fitted, keep, [](const Eigen::Vector2d&) { return true; }, fitted))
            return false;
    line = fitted;
    crossings.erase(
        std::remove_if(crossings.begin(), crossings.end(),
                       [&](const Eigen::Vector2d& p) { return std::abs(fitted.normal.dot(p) - fitted.offset) > 0.7; }),
        crossings.end());
    return true;
}

bool to_ideal(const CameraModel& camera, Line& line) {
    const Eigen::Vector2d d(-line.normal.y(), line.normal.x()), on = line.offset * line.normal;
    std::array<Eigen::Vector2d, 2> ends;
    for (int k = 0; k < 2; ++k) {
        Eigen::Vector2d xy;
        if (!camera.normalized_from_pixel(on + (k ? 10.0 : -10.0) * d, xy)) return false;
        ends[static_cast<std::size_t>(k)] =
            Eigen::Vector2d(camera.fx * xy.x() + camera.cx, camera.fy * xy.y() + camera.cy);
    }
    const Eigen::Vector2d e = (ends[1] - ends[0]).normalized();
    Eigen::Vector2d n(e.y(), -e.x());
    if (n.dot(line.normal) < 0.0) n = -n;
    line = {n, n.dot(ends[0])};
    return true;
}

bool intersect(const Line& p, const Line& q, Eigen::Vector2d& at) {
    const double det = p.normal.x() * q.normal.y() - p.normal.y() * q.normal.x();
    if (std::abs(det) < 1e-3) return false;
    at = Eigen::Vector2d((p.offset * q.normal.y() - q.offset * p.normal.y()) / det,
                         (q.offset * p.normal.x() - p.offset * q.normal.x()) / det);
    return true;
}

}  // namespace

namespace {

// Each crossing's signed distance to its side's line through the projected model corners.
void card_residuals(const CameraModel& camera, std::span<const Eigen::Vector3d, 4> card_mm, const CardQuad& quad,
                    int shift, const Transform& T, std::vector<double>& r) {
    r.clear();
    std::array<Eigen::Vector2d, 4> ideal;
    for (std::size_t i = 0; i < 4; ++i) {
        const Eigen::Vector3d X = T * card_mm[i];
        ideal[i] = Eigen::Vector2d(camera.fx * X.x() / X.z() + camera.cx, camera.fy * X.y() / X.z() + camera.cy);
    }
    for (int j = 0; j < 4; ++j) {
        const std::size_t m0 = static_cast<std::size_t>((j - shift + 8) % 4), m1 = (m0 + 1) % 4;
        const Eigen::Vector2d d = (ideal[m1] - ideal[m0]).normalized(), n(-d.y(), d.x());
        for (const Eigen::Vector2d& p : quad.edge_ideal_px[static_cast<std::size_t>(j)])
            r.push_back(n.dot(p - ideal[m0]));
    }
}

Transform stepped(const Transform& T, const Eigen::Matrix<double, 6, 1>& d) {
    Transform out = T;
    const double angle = d.head<3>().norm();
    if (angle > 0.0) out.linear() = Eigen::AngleAxisd(angle, d.head<3>() / angle).toRotationMatrix() * T.linear();
    out.translation() += d.tail<3>();
    return out;
}

}  // namespace

bool fit_card_pose(const CameraModel& camera, std::span<const Eigen::Vector3d, 4> card_mm, const CardQuad& quad,
                   int shift, CardPoseScratch& scratch, Transform& T) {
    std::vector<double>& r = scratch.r;
    std::vector<double>& rp = scratch.rp;
    std::vector<double>& rm = scratch.rm;
    std::vector<double>& trial = scratch.trial;
    card_residuals(camera, card_mm, quad, shift, T, r);
    const std::size_t n = r.size();
    if (n < 16) return false;
    auto sum_sq = [](const std::vector<double>& v) {
        double ss = 0.0;
        for (const double x : v) ss += x * x;
        return ss;
    };
    double cost = sum_sq(r), lambda = 1e-3;
    Eigen::MatrixXd& J = scratch.J;
    J.resize(static_cast<Eigen::Index>(n), 6);
    // Levenberg–Marquardt: a side cut short by the light's ramp leaves the corners' guess far
    // off along the card, where plain Gauss–Newton overshoots.
    for (int iteration = 0; iteration < 40; ++iteration) {
        const double h_t = 1e-4 * std::max(1.0, T.translation().norm());
        for (int k = 0; k < 6; ++k) {
            Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
            const double h = k < 3 ? 1e-5 : h_t;
            d(k) = h;
            card_residuals(camera, card_mm, quad, shift, stepped(T, d), rp);
            d(k) = -h;
            card_residuals(camera, card_mm, quad, shift, stepped(T, d), rm);
            if (rp.size() != n || rm.size() != n) return false;
            for (std::size_t i = 0; i < n; ++i) J(static_cast<Eigen::Index>(i), k) = (rp[i] - rm[i]) / (2.0 * h);
        }
        const Eigen::Map<const Eigen::VectorXd> res(r.data(), static_cast<Eigen::Index>(n));
        const Eigen::Matrix<double, 6, 6> A = J.transpose() * J;
        const Eigen::Matrix<double, 6, 1> g = J.transpose() * res;
        bool accepted = false;
        for (int tries = 0; tries < 8 && !accepted; ++tries) {
            Eigen::Matrix<double, 6, 6> damped = A;
            damped.diagonal() *= 1.0 + lambda;
            const Eigen::Matrix<double, 6, 1> step = damped.ldlt().solve(-g);
            if (!step.allFinite()) return false;
            const Transform candidate = stepped(T, step);
            if (candidate.translation().z() <= 0.0) {
                lambda *= 10.0;
                continue;
            }
            card_residuals(camera, card_mm, quad, shift, candidate, trial);
            const double c = trial.size() == n ? sum_sq(trial) : std::numeric_limits<double>::infinity();
            if (c < cost) {
                accepted = true;
                const bool small = cost - c < 1e-9 * cost;
                T = candidate;
                r.swap(trial);
                cost = c;
                lambda = std::max(1e-7, lambda * 0.1);
                if (small) iteration = 40;
            } else {
                lambda *= 10.0;
            }
        }
        if (!accepted) break;
    }
    return std::sqrt(cost / double(n)) < 1.0;
}

bool largest_inscribed_quad(std::span<const Eigen::Vector2d> hull, std::array<int, 4>& corners) {
    const int n = static_cast<int>(hull.size());
    if (n < 4) return false;
    double best = -1.0;
    // For the diagonal (i, j), the best third and fourth corners are the farthest from it on
    // each side; the hull is small (a digitised quadrilateral has a few vertices per side).
    for (int i = 0; i < n; ++i)
        for (int j = i + 2; j < n; ++j) {
            double left = -1.0, right = -1.0;
            int k_best = -1, l_best = -1;
            for (int k = i + 1; k < j; ++k) {
                const double a = std::abs(cross(hull[i], hull[j], hull[k]));
                if (a > left) left = a, k_best = k;
            }
            for (int l = j + 1; l < n + i; ++l) {
                const double a = std::abs(cross(hull[i], hull[j], hull[l % n]));
                if (a > right) right = a, l_best = l % n;
            }
            if (k_best < 0 || l_best < 0 || left + right <= best) continue;
            best = left + right;
            corners = {i, k_best, j, l_best};
        }
    if (best <= 0.0) return false;
    std::sort(corners.begin(), corners.end());
    return true;
}

namespace {

// Per tile: the middle of its 3×3 neighbourhood's range of block means where that range shows
// an edge; elsewhere the threshold of the nearest tiles that do (breadth first), so a flat
// background takes the level of the card's edge beside it. False when no tile has contrast.
bool card_thresholds(ImageView image, double noise_sigma, const CardOutlineLimits& limits, CardOutlineScratch& s,
                     int& tx, int& ty) {
    constexpr int kBlock = 4;
    const int bpt = std::max(1, limits.tile_px / kBlock);  // blocks per tile
    const int bw = image.width / kBlock, bh = image.height / kBlock;
    tx = (bw + bpt - 1) / bpt;
    ty = (bh + bpt - 1) / bpt;
    if (bw < 1 || bh < 1) return false;
    s.block_mean.assign(static_cast<std::size_t>(bw) * bh, 0);
    for (int by = 0; by < bh; ++by)
        for (int j = 0; j < kBlock; ++j) {
            const std::uint8_t* row = image.row(by * kBlock + j);
            std::uint16_t* out = s.block_mean.data() + static_cast<std::size_t>(by) * bw;
            for (int bx = 0; bx < bw; ++bx)
                out[bx] = static_cast<std::uint16_t>(out[bx] + row[bx * kBlock] + row[bx * kBlock + 1] +
                                                     row[bx * kBlock + 2] + row[bx * kBlock + 3]);
        }
    const std::size_t n_tiles = static_cast<std::size_t>(tx) * ty;
    s.tile_min.assign(n_tiles, UINT16_MAX);
    s.tile_max.assign(n_tiles, 0);
    for (int by = 0; by < bh; ++by)
        for (int bx = 0; bx < bw; ++bx) {
            const std::size_t t = static_cast<std::size_t>(by / bpt) * tx + bx / bpt;
            const std::uint16_t v = s.block_mean[static_cast<std::size_t>(by) * bw + bx];
            s.tile_min[t] = std::min(s.tile_min[t], v);
            s.tile_max[t] = std::max(s.tile_max[t], v);
        }
    // Block sums are 16 pixels: the contrast and the noise in those units.
    const double min_range =
        double(kBlock * kBlock) * std::max(limits.min_contrast, limits.min_contrast_noise * noise_sigma);
    s.tile_threshold.assign(n_tiles, -1);
    s.stack.clear();
    for (int y = 0; y < ty; ++y)
        for (int x = 0; x < tx; ++x) {
            int lo = UINT16_MAX, hi = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int u = x + dx, v = y + dy;
                    if (u < 0 || v < 0 || u >= tx || v >= ty) continue;
                    const std::size_t t = static_cast<std::size_t>(v) * tx + u;
                    lo = std::min<int>(lo, s.tile_min[t]);
                    hi = std::max<int>(hi, s.tile_max[t]);
                }
            if (hi - lo < min_range) continue;
            const std::size_t t = static_cast<std::size_t>(y) * tx + x;
            s.tile_threshold[t] =
                static_cast<std::int16_t>(std::clamp((lo + hi + kBlock * kBlock) / (2 * kBlock * kBlock), 1, 255));
            s.stack.push_back(static_cast<std::int32_t>(t));
        }
    if (s.stack.empty()) return false;
    for (std::size_t head = 0; head < s.stack.size(); ++head) {
        const int t = s.stack[head], x = t % tx, y = t / tx;
        const std::array<std::array<int, 2>, 4> steps{{{-1, 0}, {1, 0}, {0, -1}, {0, 1}}};
        for (const auto& [dx, dy] : steps) {
            const int u = x + dx, v = y + dy;
            if (u < 0 || v < 0 || u >= tx || v >= ty) continue;
            const std::size_t n = static_cast<std::size_t>(v) * tx + u;
            if (s.tile_threshold[n] >= 0) continue;
            s.tile_threshold[n] = s.tile_threshold[static_cast<std::size_t>(t)];
            s.stack.push_back(static_cast<std::int32_t>(n));
        }
    }
    return true;
}

// The image halved (2×2 means): the outline is found there, at a quarter of the labelling's
// cost, and measured on the full image (refine_side).
void halve(ImageView image, std::vector<std::uint8_t>& out, int& w, int& h) {
    w = image.width / 2;
    h = image.height / 2;
    out.resize(static_cast<std::size_t>(w) * h);
    for (int y = 0; y < h; ++y) {
        const std::uint8_t* r0 = image.row(2 * y);
        const std::uint8_t* r1 = image.row(2 * y + 1);
        std::uint8_t* o = out.data() + static_cast<std::size_t>(y) * w;
        for (int x = 0; x < w; ++x)
            o[x] = static_cast<std::uint8_t>((r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1] + 2) / 4);
    }
}

}  // namespace

int find_card_quads(ImageView image, const CameraModel& camera, double noise_sigma, const CardOutlineLimits& limits,
                    CardOutlineScratch& scratch, std::span<CardQuad> out) {
    int tx = 0, ty = 0;
    if (!card_thresholds(image, noise_sigma, limits, scratch, tx, ty)) return 0;
    int hw = 0, hh = 0;
    halve(image, scratch.half, hw, hh);
    scratch.components.configure_at_least(hw, hh);
    scratch.tile_low.resize(scratch.tile_threshold.size());
    for (std::size_t t = 0; t < scratch.tile_threshold.size(); ++t)
        scratch.tile_low[t] = static_cast<std::uint8_t>(scratch.tile_threshold[t]);
    const TileThresholds half_tiles{limits.tile_px / 2, tx, ty, scratch.tile_low.data(), scratch.tile_low.data()};
    const ImageView half{scratch.half.data(), hw, hh, hw};
    scratch.components.label(half, half_tiles);
    const auto comps = scratch.components.components();
    const auto runs = scratch.components.runs();
    const double min_step = std::max(limits.min_contrast, limits.min_contrast_noise * noise_sigma);
    scratch.order.clear();
    for (std::uint32_t i = 0; i < comps.size(); ++i) {
        const Component& c = comps[i];
        if (c.dark || c.touches_border(hw, hh)) continue;
        const double area = 4.0 * double(c.area);  // full-image pixels
        const double box = double(c.x_max - c.x_min + 1) * double(c.y_max - c.y_min + 1);
        // A quadrilateral fills at least a third of its bounding box (a thin one seen across
        // its diagonal fills half; perspective takes some).
        if (area < limits.min_fill * limits.min_area_px || area > limits.max_area_px || double(c.area) < 0.3 * box)
            continue;
        scratch.order.emplace_back(-area, static_cast<std::int32_t>(i));
    }
    std::sort(scratch.order.begin(), scratch.order.end());
    int n_out = 0;
    for (const auto& [neg_area, index] : scratch.order) {
        if (n_out >= static_cast<int>(out.size())) break;
        const Component& c = comps[static_cast<std::size_t>(index)];
        // Its pixels with a 4-neighbour outside it (the outline, and the rims of the rings'
        // holes), from its runs, on a mask with a pixel of border.
        const int w = c.x_max - c.x_min + 3, h = c.y_max - c.y_min + 3;
        scratch.mask.assign(static_cast<std::size_t>(w) * h, 0);
        const auto top =
            std::lower_bound(runs.begin(), runs.end(), c.y_min, [](const Run& r, int y) { return int(r.y) < y; });
        for (auto r = top; r != runs.end() && int(r->y) <= c.y_max; ++r) {
            if (r->component != static_cast<std::uint32_t>(index)) continue;
            std::uint8_t* row = scratch.mask.data() + static_cast<std::size_t>(r->y - c.y_min + 1) * w;
            std::fill(row + (r->x0 - c.x_min + 1), row + (r->x1 - c.x_min + 1), std::uint8_t{1});
        }
        scratch.boundary.clear();
        for (int y = 1; y + 1 < h; ++y)
            for (int x = 1; x + 1 < w; ++x) {
                const std::uint8_t* m = scratch.mask.data() + static_cast<std::size_t>(y) * w + x;
                if (*m && !(m[-1] && m[1] && m[-w] && m[w]))
                    scratch.boundary.emplace_back(c.x_min + x - 1, c.y_min + y - 1);
            }
        std::vector<Eigen::Vector2d>& hull = scratch.hull;
        convex_hull(scratch.boundary, hull);
        if (hull.size() < 4 || hull.size() > 96) continue;
        std::array<int, 4> at{};
        if (!largest_inscribed_quad(hull, at)) continue;
        std::array<Eigen::Vector2d, 4> rough;
        for (int i = 0; i < 4; ++i) rough[static_cast<std::size_t>(i)] = hull[static_cast<std::size_t>(at[i])];
        const double hull_area = 0.5 * signed_area2(hull), rough_area = 0.5 * signed_area2(rough);
        if (rough_area < limits.min_hull_in_quad * hull_area) continue;
        const Eigen::Vector2d inside = 0.25 * (rough[0] + rough[1] + rough[2] + rough[3]);
        std::array<Eigen::Vector2d, 4> corner_px;  // in the full image
        for (std::size_t i = 0; i < 4; ++i) corner_px[i] = 2.0 * rough[i] + Eigen::Vector2d(0.5, 0.5);
        const double first = (rough[0] - rough[1]).norm() + (rough[2] - rough[3]).norm();
        const double second = (rough[1] - rough[2]).norm() + (rough[3] - rough[0]).norm();
        const bool alike = std::max(first, second) < limits.sides_alike * std::min(first, second);
        std::array<Line, 4> sides;
        CardQuad& q = out[static_cast<std::size_t>(n_out)];
        bool ok = true;
        int refined = 0;
        for (std::size_t i = 0; i < 4 && ok; ++i) {
            fit_side(scratch.boundary, rough[i], rough[(i + 1) % 4], inside, limits.side_band_px, sides[i]);
            // Half-image pixel centres (x, y) are the full image's (2x + 0.5, 2y + 0.5).
            sides[i].offset = 2.0 * sides[i].offset + 0.5 * (sides[i].normal.x() + sides[i].normal.y());
            const bool long_side = (i % 2 == 0) == (first >= second);
            Line edge = sides[i];
            if (refine_side(image, nullptr, min_step, long_side, alike, edge, corner_px[i], corner_px[(i + 1) % 4],
                            q.edge_ideal_px[i]) &&
                refine_side(image, &camera, min_step, long_side, alike, edge, corner_px[i], corner_px[(i + 1) % 4],
                            q.edge_ideal_px[i])) {
                sides[i] = edge;
                ++refined;
                continue;
            }
            // No edge to measure along this side (saturated, or too faint): the outline's own
            // line, in ideal pixels, and no crossings for the pose.
            q.edge_ideal_px[i].clear();
            ok = ok && to_ideal(camera, sides[i]);
        }
        if (refined < 3) ok = false;
        if (!ok) continue;
        for (std::size_t i = 0; i < 4 && ok; ++i) {
            Eigen::Vector2d ideal = Eigen::Vector2d::Zero();
            ok = intersect(sides[(i + 3) % 4], sides[i], ideal);
            q.corners_px[i] = camera.pixel_from_normalized(
                Eigen::Vector2d((ideal.x() - camera.cx) / camera.fx, (ideal.y() - camera.cy) / camera.fy));
        }
        if (!ok) continue;
        q.area_px = 0.5 * signed_area2(q.corners_px);
        for (std::size_t i = 0; i < 4 && ok; ++i)
            ok = (q.corners_px[i] - q.corners_px[(i + 1) % 4]).norm() >= limits.min_side_px &&
                 cross(q.corners_px[i], q.corners_px[(i + 1) % 4], q.corners_px[(i + 2) % 4]) > 0.0;
        if (!ok || q.area_px < limits.min_area_px || q.area_px > limits.max_area_px ||
            4.0 * double(c.area) < limits.min_fill * q.area_px)
            continue;
        ++n_out;
    }
    return n_out;
}

}  // namespace teleaid
