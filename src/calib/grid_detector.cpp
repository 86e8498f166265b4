#include "teleaid/calib/grid_detector.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace teleaid {

namespace {

// A measured ratio² within this factor of a kind's is that kind; else the kind is unknown.
constexpr double kKindTolerance = 1.35;

struct Node {
    Eigen::Vector2d p;       // centre, ideal (undistorted) pixels: growth works here
    Eigen::Vector2d px;      // centre, distorted image
    Eigen::Matrix2d whiten;  // maps the outer ellipse onto the unit circle (about its centre)
    double radius = 0.0;
    int kind = -1;
    bool concentric = false;
    int a = 0, b = 0;
    bool placed = false;
};

double cross2(const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); }

// Lattice → image map fitted to nearby numbered cells: a homography from six cells, an affine
// map from three.
struct LocalMap {
    Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
    Eigen::Vector2d operator()(double a, double b) const {
        const Eigen::Vector3d q = H * Eigen::Vector3d(a, b, 1.0);
        return q.head<2>() / q.z();
    }
};

bool fit_local_map(const std::vector<Eigen::Vector2d>& lattice, const std::vector<Eigen::Vector2d>& image,
                   LocalMap& out) {
    const int n = static_cast<int>(lattice.size());
    if (n < 3) return false;
    // Condition both sides: centroids to the origin, unit mean spread.
    Eigen::Vector2d ml = Eigen::Vector2d::Zero(), mi = Eigen::Vector2d::Zero();
    for (int k = 0; k < n; ++k) {
        ml += lattice[k] / n;
        mi += image[k] / n;
    }
    double sl = 0.0, si = 0.0;
    for (int k = 0; k < n; ++k) {
        sl += (lattice[k] - ml).norm() / n;
        si += (image[k] - mi).norm() / n;
    }
    if (!(sl > 1e-9) || !(si > 1e-9)) return false;
    Eigen::Matrix3d Tl, Ti;
    Tl << 1 / sl, 0, -ml.x() / sl, 0, 1 / sl, -ml.y() / sl, 0, 0, 1;
    Ti << 1 / si, 0, -mi.x() / si, 0, 1 / si, -mi.y() / si, 0, 0, 1;
    Eigen::Matrix3d Hn = Eigen::Matrix3d::Identity();
    if (n >= 6) {
        Eigen::MatrixXd A(2 * n, 9);
        for (int k = 0; k < n; ++k) {
            const Eigen::Vector2d X = (lattice[k] - ml) / sl, x = (image[k] - mi) / si;
            A.row(2 * k) << X.x(), X.y(), 1, 0, 0, 0, -x.x() * X.x(), -x.x() * X.y(), -x.x();
            A.row(2 * k + 1) << 0, 0, 0, X.x(), X.y(), 1, -x.y() * X.x(), -x.y() * X.y(), -x.y();
        }
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
        const Eigen::VectorXd& s = svd.singularValues();
        if (!(s(7) > 1e-9 * s(0))) return false;  // degenerate (collinear cells)
        const Eigen::VectorXd h = svd.matrixV().col(8);
        Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
    } else {
        Eigen::MatrixXd A(n, 3);
        Eigen::MatrixXd B(n, 2);
        for (int k = 0; k < n; ++k) {
            const Eigen::Vector2d X = (lattice[k] - ml) / sl, x = (image[k] - mi) / si;
            A.row(k) << X.x(), X.y(), 1.0;
            B.row(k) << x.x(), x.y();
        }
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
        if (!(svd.singularValues()(2) > 1e-6 * svd.singularValues()(0))) return false;
        const Eigen::MatrixXd M = svd.solve(B);  // 3 × 2
        Hn << M(0, 0), M(1, 0), M(2, 0), M(0, 1), M(1, 1), M(2, 1), 0, 0, 1;
    }
    out.H = Ti.inverse() * Hn * Tl;
    return out.H.allFinite() && std::abs(out.H(2, 2)) > 0.0;
}

// The lattice grown from one seed.
class Lattice {
public:
    Lattice(std::vector<Node>& nodes, const GridTarget& target, const GridDetectorParams& params)
        : nodes_(nodes), target_(target), params_(params) {
        half_ = std::max(target.rows, target.cols) + 2;
        side_ = 2 * half_ + 1;
        cell_.assign(static_cast<std::size_t>(side_ * side_), -1);
    }
    int count() const { return count_; }
    int at(int a, int b) const {
        if (std::abs(a) > half_ || std::abs(b) > half_) return -1;
        return cell_[static_cast<std::size_t>((b + half_) * side_ + a + half_)];
    }
    int min_a = 0, max_a = 0, min_b = 0, max_b = 0;

    void place(int node, int a, int b) {
        cell_[static_cast<std::size_t>((b + half_) * side_ + a + half_)] = node;
        Node& n = nodes_[static_cast<std::size_t>(node)];
        n.a = a;
        n.b = b;
        n.placed = true;
        if (count_ == 0) {
            min_a = max_a = a;
            min_b = max_b = b;
        }
        min_a = std::min(min_a, a);
        max_a = std::max(max_a, a);
        min_b = std::min(min_b, b);
        max_b = std::max(max_b, b);
        ++count_;
    }

    // The grid fits the lattice's extent in one of its two orientations.
    bool extent_fits(int a, int b) const {
        const int ea = std::max(max_a, a) - std::min(min_a, a) + 1, eb = std::max(max_b, b) - std::min(min_b, b) + 1;
        return (ea <= target_.cols && eb <= target_.rows) || (ea <= target_.rows && eb <= target_.cols);
    }

    void grow() {
        std::vector<std::pair<int, std::pair<int, int>>> frontier;
        for (int pass = 0; pass < 4 * target_.size(); ++pass) {
            frontier.clear();
            for (int b = min_b - 1; b <= max_b + 1; ++b)
                for (int a = min_a - 1; a <= max_a + 1; ++a) {
                    if (std::abs(a) >= half_ || std::abs(b) >= half_ || at(a, b) >= 0) continue;
                    int around = 0;
                    for (int db = -1; db <= 1; ++db)
                        for (int da = -1; da <= 1; ++da) around += (da || db) && at(a + da, b + db) >= 0 ? 1 : 0;
                    const bool edge_neighbour =
                        at(a - 1, b) >= 0 || at(a + 1, b) >= 0 || at(a, b - 1) >= 0 || at(a, b + 1) >= 0;
                    if (edge_neighbour) frontier.push_back({around, {a, b}});
                }
            std::stable_sort(frontier.begin(), frontier.end(),
                             [](const auto& x, const auto& y) { return x.first > y.first; });
            bool any = false;
            for (const auto& f : frontier) any = try_cell(f.second.first, f.second.second) || any;
            if (!any) return;
        }
    }

private:
    bool try_cell(int a, int b) {
        if (at(a, b) >= 0 || !extent_fits(a, b)) return false;
        std::vector<Eigen::Vector2d> lat, img;
        double support_radius = 0.0;
        int adjacent = 0;
        for (int reach = 2; reach <= 3 && lat.size() < 6; ++reach) {
            lat.clear();
            img.clear();
            for (int db = -reach; db <= reach; ++db)
                for (int da = -reach; da <= reach; ++da) {
                    const int j = at(a + da, b + db);
                    if (j < 0) continue;
                    lat.emplace_back(a + da, b + db);
                    img.push_back(nodes_[static_cast<std::size_t>(j)].p);
                }
        }
        for (int db = -1; db <= 1; ++db)
            for (int da = -1; da <= 1; ++da) {
                const int j = at(a + da, b + db);
                if (j < 0) continue;
                support_radius += nodes_[static_cast<std::size_t>(j)].radius;
                ++adjacent;
            }
        if (adjacent == 0) return false;
        support_radius /= adjacent;
        LocalMap map;
        if (!fit_local_map(lat, img, map)) return false;
        const Eigen::Vector2d pred = map(a, b);
        const double spacing = std::min((map(a + 1, b) - pred).norm(), (map(a, b + 1) - pred).norm());
        if (!std::isfinite(spacing) || !(spacing > 2.0)) return false;
        int best = -1;
        double d1 = INFINITY, d2 = INFINITY;
        for (std::size_t j = 0; j < nodes_.size(); ++j) {
            const double d = (nodes_[j].p - pred).norm();
            if (d < d1) {
                d2 = d1;
                d1 = d;
                best = static_cast<int>(j);
            } else if (d < d2) {
                d2 = d;
            }
        }
        if (best < 0 || nodes_[static_cast<std::size_t>(best)].placed) return false;
        if (d1 > params_.cell_tolerance * spacing || d2 < 2.0 * params_.cell_tolerance * spacing) return false;
        const double ratio = nodes_[static_cast<std::size_t>(best)].radius / support_radius;
        if (ratio > params_.max_size_ratio || ratio < 1.0 / params_.max_size_ratio) return false;
        place(best, a, b);
        return true;
    }

    std::vector<Node>& nodes_;
    const GridTarget& target_;
    const GridDetectorParams& params_;
    std::vector<int> cell_;
    int half_ = 0, side_ = 0, count_ = 0;
};

// A seed's four neighbours, in lattice order (1,0), (0,1), (−1,0), (0,−1); false if it has none.
bool seed_neighbours(const std::vector<Node>& nodes, int i, double expected, const GridDetectorParams& params,
                     std::array<int, 4>& out) {
    const Node& s = nodes[static_cast<std::size_t>(i)];
    std::vector<std::pair<double, int>> cand;  // angle, node
    for (std::size_t j = 0; j < nodes.size(); ++j) {
        if (static_cast<int>(j) == i) continue;
        const Eigen::Vector2d v = s.whiten * (nodes[j].p - s.p);
        if (std::abs(v.norm() / expected - 1.0) > params.seed_spacing_tolerance) continue;
        cand.emplace_back(std::atan2(v.y(), v.x()), static_cast<int>(j));
    }
    if (cand.size() != 4) return false;
    std::sort(cand.begin(), cand.end());
    const double tol = params.seed_angle_tolerance_deg * std::numbers::pi / 180.0;
    for (int k = 0; k < 4; ++k) {
        double d = cand[static_cast<std::size_t>((k + 1) % 4)].first - cand[static_cast<std::size_t>(k)].first;
        if (d < 0.0) d += 2.0 * std::numbers::pi;
        if (std::abs(d - 0.5 * std::numbers::pi) > tol) return false;
    }
    for (int k = 0; k < 4; ++k) out[static_cast<std::size_t>(k)] = cand[static_cast<std::size_t>(k)].second;
    // Ascending atan2 in image coordinates (y down) turns +x towards +y: the lattice (a, b) is
    // then oriented like the target's (x, y) seen from the front.
    return cross2(nodes[static_cast<std::size_t>(out[0])].p - s.p, nodes[static_cast<std::size_t>(out[1])].p - s.p) >
           0.0;
}

// A CCC as a lattice node: its centre, the whitening of its outer ellipse, its size, and its
// kind where its hole's ratio says which.
Node node_of(const Ccc& c, const GridTarget& target) {
    Node n;
    n.p = c.centre_ideal_px;
    n.px = c.centre_px;
    const double a = std::max(c.outer.semi_major, 1e-6), b = std::max(c.outer.semi_minor, 1e-6);
    const Eigen::Matrix2d R = Eigen::Rotation2Dd(c.outer.angle).toRotationMatrix();
    n.whiten = R * Eigen::Vector2d(1.0 / a, 1.0 / b).asDiagonal() * R.transpose();
    n.radius = std::sqrt(a * b);
    n.concentric = c.concentric;
    if (c.concentric && c.ratio_sq > 0.0) {
        double best = kKindTolerance;
        for (std::size_t k = 0; k < target.kind_ratio_sq.size(); ++k) {
            const double f = std::max(c.ratio_sq / target.kind_ratio_sq[k], target.kind_ratio_sq[k] / c.ratio_sq);
            if (f < best) {
                best = f;
                n.kind = static_cast<int>(k);
            }
        }
    }
    return n;
}

// The nodes nearest the middle of all of them first: the likeliest seeds inside the grid.
std::vector<int> seeds_from_the_middle(const std::vector<Node>& nodes) {
    Eigen::Vector2d middle = Eigen::Vector2d::Zero();
    for (const Node& n : nodes) middle += n.p / static_cast<double>(nodes.size());
    std::vector<int> order(nodes.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::sort(order.begin(), order.end(), [&](int x, int y) {
        return (nodes[static_cast<std::size_t>(x)].p - middle).squaredNorm() <
               (nodes[static_cast<std::size_t>(y)].p - middle).squaredNorm();
    });
    return order;
}

// Whether the lattice holds a whole q×q block of circles of known kind.
bool has_a_known_block(const Lattice& lattice, const std::vector<Node>& nodes, int q) {
    for (int b0 = lattice.min_b; b0 + q - 1 <= lattice.max_b; ++b0)
        for (int a0 = lattice.min_a; a0 + q - 1 <= lattice.max_a; ++a0) {
            bool full = true;
            for (int db = 0; db < q && full; ++db)
                for (int da = 0; da < q && full; ++da) {
                    const int j = lattice.at(a0 + da, b0 + db);
                    full = j >= 0 && nodes[static_cast<std::size_t>(j)].kind >= 0;
                }
            if (full) return true;
        }
    return false;
}

}  // namespace

CccParams GridDetectorParams::default_ccc_params() {
    CccParams p;
    p.rays = 128;            // rings of 8–40 px radius: about one ray per perimeter pixel
    p.max_candidates = 512;  // a whole grid and its surroundings
    p.min_area_ratio = 0.5;  // ring area / hole area spans both kinds, blurred
    p.max_area_ratio = 30.0;
    return p;
}

GridDetector::GridDetector(const GridTarget& target, int width, int height, const GridDetectorParams& params)
    : target_(target), params_(params), width_(width), height_(height) {
    // The extractor checks the ratio against one model: the kinds' geometric mean, with a
    // tolerance that takes in every kind (blur and perspective included).
    const double lo = target_.kind_ratio_sq.front(), hi = target_.kind_ratio_sq.back();
    const double mid = std::sqrt(lo * hi);
    ccc_model_.ring_outer_diameter_mm = target_.ring_outer_diameter_mm;
    ccc_model_.ring_inner_diameter_mm = target_.ring_outer_diameter_mm / std::sqrt(mid);
    params_.ccc.max_ratio_deviation =
        std::max(params_.ccc.max_ratio_deviation, std::max(1.4 * hi / mid - 1.0, 1.0 - lo / (1.4 * mid)));
    threshold_.configure(width, height, params_.threshold);
    components_.configure(width, height);
    extractor_.configure(params_.ccc, params_.ccc.max_candidates);
}

GridDetection GridDetector::detect(ImageView image, const CameraModel& camera) {
    GridDetection out;
    if (image.width > width_ || image.height > height_ || image.empty()) {
        out.reason = "image larger than the detector was configured for";
        return out;
    }
    const TileThresholds thresholds = threshold_.compute(image);
    components_.label(image, thresholds);
    const auto cccs =
        extractor_.extract(image, components_, Eigen::Vector2i::Zero(), camera, ccc_model_, params_.components);
    out.cccs_seen = static_cast<int>(cccs.size());
    if (out.cccs_seen < params_.min_points) {
        out.reason = "only " + std::to_string(out.cccs_seen) + " CCCs in view";
        return out;
    }
    std::vector<Node> nodes;
    nodes.reserve(cccs.size());
    for (const Ccc& c : cccs) nodes.push_back(node_of(c, target_));

    const std::vector<int> order = seeds_from_the_middle(nodes);
    const double expected = target_.pitch_mm / (0.5 * target_.ring_outer_diameter_mm);
    const int q = target_.decode_block;
    int seeds = 0;
    std::string reason = "no CCC with four neighbours at the grid's spacing";
    std::vector<Node> best_nodes;
    Placement best_placement;
    int best_count = 0;
    for (int i : order) {
        if (seeds >= params_.max_seeds) break;
        std::array<int, 4> nb{};
        if (!seed_neighbours(nodes, i, expected, params_, nb)) continue;
        ++seeds;
        std::vector<Node> trial = nodes;
        for (Node& n : trial) n.placed = false;
        Lattice lattice(trial, target_, params_);
        lattice.place(i, 0, 0);
        lattice.place(nb[0], 1, 0);
        lattice.place(nb[1], 0, 1);
        lattice.place(nb[2], -1, 0);
        lattice.place(nb[3], 0, -1);
        lattice.grow();
        out.lattice_cells = std::max(out.lattice_cells, lattice.count());
        if (lattice.count() < params_.min_points) {
            reason = "the grid grew to only " + std::to_string(lattice.count()) + " circles";
            continue;
        }
        // A whole q×q block of circles of known kind guarantees a unique numbering.
        const bool block = has_a_known_block(lattice, trial, q);
        if (!block) {
            reason = "no whole " + std::to_string(q) + "x" + std::to_string(q) +
                     " block of circles in view: the numbering could be ambiguous";
            continue;
        }
        std::vector<LatticeCell> cells;
        for (const Node& n : trial)
            if (n.placed) cells.push_back(LatticeCell{n.a, n.b, n.kind});
        std::vector<Placement> placements;
        const int count = count_placements(target_, cells, &placements);
        out.placements = count;
        if (count != 1) {
            reason = count == 0 ? "the circles' kinds fit no place on the grid (a decoy, or a misread marker)"
                                : "the markers in view fit " + std::to_string(count) + " places on the grid";
            continue;
        }
        if (lattice.count() > best_count) {
            best_count = lattice.count();
            best_nodes = std::move(trial);
            best_placement = placements[0];
        }
        if (best_count * 10 >= static_cast<int>(nodes.size()) * 7) break;  // most CCCs are on it: done
    }
    if (best_count == 0) {
        out.reason = reason;
        return out;
    }
    out.found = true;
    out.placements = 1;
    out.lattice_cells = best_count;
    for (const Node& n : best_nodes) {
        if (!n.placed) continue;
        int col, row;
        best_placement.apply(n.a, n.b, col, row);
        GridPoint p;
        p.id = target_.id(row, col);
        p.centre_px = n.px;
        p.concentric = n.concentric;
        p.kind = n.kind;
        p.radius_px = n.radius;
        out.points.push_back(p);
    }
    std::sort(out.points.begin(), out.points.end(), [](const GridPoint& x, const GridPoint& y) { return x.id < y.id; });
    return out;
}

}  // namespace teleaid
