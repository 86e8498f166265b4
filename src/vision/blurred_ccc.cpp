#include "teleaid/vision/blurred_ccc.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace teleaid {

namespace {

// Bilinear value and gradient at (u, v); false outside the image's interior.
inline bool sample_grad(ImageView image, double u, double v, float& value, float& gu, float& gv) {
    if (!(u >= 0.0 && v >= 0.0 && u < image.width - 1 && v < image.height - 1)) return false;
    const int x = static_cast<int>(u), y = static_cast<int>(v);
    const float fx = static_cast<float>(u - x), fy = static_cast<float>(v - y);
    const std::uint8_t* r0 = image.row(y) + x;
    const std::uint8_t* r1 = r0 + image.stride;
    const float a = r0[0], b = r0[1], c = r1[0], d = r1[1];
    const float top = a + fx * (b - a), bottom = c + fx * (d - c);
    value = top + fy * (bottom - top);
    gu = (b - a) + fy * ((d - c) - (b - a));
    gv = bottom - top;
    return true;
}

inline float sample(ImageView image, double u, double v) {
    float value = 0.0f, gu, gv;
    if (!sample_grad(image, std::clamp(u, 0.0, image.width - 1.001), std::clamp(v, 0.0, image.height - 1.001), value,
                     gu, gv))
        return 0.0f;
    return value;
}

float median_of(float* v, int n) {
    if (n <= 0) return 0.0f;
    std::nth_element(v, v + n / 2, v + n);
    return v[n / 2];
}

// The smeared ring's footprint: the ellipse {x ᵀ Q x ≤ 1} swept along the segment ±s/2.
struct Footprint {
    Eigen::Matrix2d Q;  // grown by the margin
    Eigen::Vector2d u = Eigen::Vector2d::UnitX();
    double half_length = 0.0;
    double qu_inv = 0.0;          // 1 / (uᵀ Q u)
    Eigen::Vector2d half_extent;  // bounding half-sizes

    Footprint(const Eigen::Matrix2d& outer_form, const Eigen::Vector2d& streak, double margin) {
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(outer_form);
        Eigen::Vector2d axes = es.eigenvalues().cwiseMax(1e-6).cwiseSqrt().cwiseInverse();  // semi-axes
        axes.array() += margin;
        Q = es.eigenvectors() * axes.cwiseInverse().cwiseAbs2().asDiagonal() * es.eigenvectors().transpose();
        const double L = streak.norm();
        if (L > 1e-9) u = streak / L;
        half_length = 0.5 * L;
        qu_inv = 1.0 / u.dot(Q * u);
        // Ellipse extent along x and y: sqrt((Q⁻¹)_xx), sqrt((Q⁻¹)_yy).
        const Eigen::Matrix2d Qi = Q.inverse();
        half_extent = Eigen::Vector2d(std::sqrt(Qi(0, 0)) + half_length * std::abs(u.x()),
                                      std::sqrt(Qi(1, 1)) + half_length * std::abs(u.y()));
    }
    bool inside(const Eigen::Vector2d& q) const {
        const double t = std::clamp(q.dot(Q * u) * qu_inv, -half_length, half_length);
        const Eigen::Vector2d r = q - t * u;
        return r.dot(Q * r) <= 1.0;
    }
};

// The darkness moments of a mask about a point: mass, first and second moments.
struct DarknessMoments {
    double mass = 0.0;
    Eigen::Vector2d first = Eigen::Vector2d::Zero();
    Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
};

// The ring's size and streak from the darkness moments' covariance M: the streak is the
// moments' excess over the sharp ring's along one direction (defocus adds the same to every
// direction, so only the eigenvalue difference counts), oriented like the expected streak.
void shape_from_moments(const Eigen::Matrix2d& M, double k2, const Eigen::Matrix2d& outer_cov,
                        const Eigen::Vector2d& expected_streak, double& radius_px, Eigen::Vector2d& streak_px) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> em(M);
    radius_px = 2.0 * std::sqrt(std::max(0.0, em.eigenvalues()(0)) / (1.0 + k2));
    const Eigen::Matrix2d excess = M - (1.0 + k2) * outer_cov;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(excess);
    streak_px = std::sqrt(12.0 * std::max(0.0, es.eigenvalues()(1) - es.eigenvalues()(0))) * es.eigenvectors().col(1);
    if (streak_px.dot(expected_streak) < 0.0) streak_px = -streak_px;
}

// The pixels under a footprint, in the meter's scratch (mask_x, mask_y; `values` for the
// per-pixel work of each stage).
class RingMask {
public:
    RingMask(ImageView image, std::vector<int>& mask_x, std::vector<int>& mask_y, std::vector<float>& values)
        : image_(image), x_(mask_x), y_(mask_y), values_(values) {}

    // The card edges, for the expected streak: a pixel closer to an edge than the smear of
    // what lies beyond reaches, or mirroring one about the centre, is left out of every mask.
    // The edges are held at their distance from the centre, which the prediction's error does
    // not change, so the slab kept moves with the centre as the fit moves it.
    void keep_off_card_edges(const BlurredRingGuess& guess) {
        edges_ = guess.card_edge_count;
        for (int e = 0; e < edges_; ++e) {
            const CardEdge& edge = guess.card_edges[static_cast<std::size_t>(e)];
            const double distance = edge.normal.dot(guess.centre_px) - edge.offset_px;
            const double smear = 0.5 * std::abs(guess.streak_px.dot(edge.normal)) + 0.1 * guess.streak_px.norm();
            normal_[e] = edge.normal;
            half_width_[e] = std::max(kMinSlabHalfWidthPx, distance - smear - kCardEdgeMarginPx);
        }
    }
    int left_out() const { return left_out_; }

    // Collects the footprint's pixels about centre; returns their count, -1 if it leaves the
    // image, 0 if it is too large.
    int collect(const Footprint& fp, const Eigen::Vector2d& centre) {
        const int x0 = static_cast<int>(std::floor(centre.x() - fp.half_extent.x()));
        const int x1 = static_cast<int>(std::ceil(centre.x() + fp.half_extent.x()));
        const int y0 = static_cast<int>(std::floor(centre.y() - fp.half_extent.y()));
        const int y1 = static_cast<int>(std::ceil(centre.y() + fp.half_extent.y()));
        if (x0 < 1 || y0 < 1 || x1 >= image_.width - 2 || y1 >= image_.height - 2) return -1;
        const int max_pixels = static_cast<int>(x_.size());
        int n = 0;
        left_out_ = 0;
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x)
                if (fp.inside(Eigen::Vector2d(x - centre.x(), y - centre.y()))) {
                    if (near_card_edge(Eigen::Vector2d(x - centre.x(), y - centre.y()))) {
                        ++left_out_;
                        continue;
                    }
                    if (n >= max_pixels) return 0;
                    x_[static_cast<std::size_t>(n)] = x;
                    y_[static_cast<std::size_t>(n)] = y;
                    ++n;
                }
        return n;
    }

    // The background: the card's white around the ring, the 80th percentile of a one-pixel
    // frame just outside the footprint's box (the frame may cross the card's edge, clutter).
    double background_of(const Footprint& fp, const Eigen::Vector2d& centre) {
        const int x0 = std::max(0, static_cast<int>(std::floor(centre.x() - fp.half_extent.x())) - 2);
        const int x1 = std::min(image_.width - 1, static_cast<int>(std::ceil(centre.x() + fp.half_extent.x())) + 2);
        const int y0 = std::max(0, static_cast<int>(std::floor(centre.y() - fp.half_extent.y())) - 2);
        const int y1 = std::min(image_.height - 1, static_cast<int>(std::ceil(centre.y() + fp.half_extent.y())) + 2);
        float* v = values_.data();
        int n = 0;
        const int cap = static_cast<int>(values_.size());
        for (int x = x0; x <= x1 && n + 2 < cap; ++x) {
            v[n++] = image_.row(y0)[x];
            v[n++] = image_.row(y1)[x];
        }
        for (int y = y0 + 1; y < y1 && n + 2 < cap; ++y) {
            v[n++] = image_.row(y)[x0];
            v[n++] = image_.row(y)[x1];
        }
        if (n == 0) return 0.0;
        std::nth_element(v, v + (4 * n) / 5, v + n);
        return static_cast<double>(v[(4 * n) / 5]);
    }

    int x(int i) const { return x_[static_cast<std::size_t>(i)]; }
    int y(int i) const { return y_[static_cast<std::size_t>(i)]; }
    std::uint8_t pixel(int i) const { return image_.row(y(i))[x(i)]; }
    Eigen::Vector2d offset(int i, const Eigen::Vector2d& c) const {
        return Eigen::Vector2d(x(i) - c.x(), y(i) - c.y());
    }
    float* scratch() { return values_.data(); }
    ImageView image() const { return image_; }

    float darkest(int n, double background) const {
        float d = 0.0f;
        for (int i = 0; i < n; ++i) d = std::max(d, static_cast<float>(background - pixel(i)));
        return d;
    }

    // Moments of the darkness above `floor` about c, over the first n pixels that `use` keeps.
    // Weights that are point-symmetric for a point-symmetric ring keep the centroid its centre.
    template <class Use>
    DarknessMoments moments(int n, double background, double floor, const Eigen::Vector2d& c, Use use) const {
        DarknessMoments m;
        for (int i = 0; i < n; ++i) {
            if (!use(i)) continue;
            const double d = std::max(0.0, background - pixel(i) - floor);
            const Eigen::Vector2d q = offset(i, c);
            m.mass += d;
            m.first += d * q;
            m.second += d * q * q.transpose();
        }
        return m;
    }

private:
    // Beyond the blur (and the half pixel a mask lags its centre by in the symmetry fit).
    static constexpr double kCardEdgeMarginPx = 2.0;
    // A slab no thinner than this is kept (the smear then covers the ring: other checks fail).
    static constexpr double kMinSlabHalfWidthPx = 2.0;
    // q about the centre: outside the slab |n · q| <= half width of some edge.
    bool near_card_edge(const Eigen::Vector2d& q) const {
        for (int e = 0; e < edges_; ++e)
            if (std::abs(normal_[e].dot(q)) > half_width_[e]) return true;
        return false;
    }

    ImageView image_;
    std::vector<int>& x_;
    std::vector<int>& y_;
    std::vector<float>& values_;
    std::array<Eigen::Vector2d, 4> normal_{};
    std::array<double, 4> half_width_{};
    int edges_ = 0;
    int left_out_ = 0;
};

const char* mask_failure(int n) { return n < 0 ? "ring window leaves the image" : "ring window too large"; }

// 0. Where the prediction is loose: a box matched filter over the uncertainty (the mean grey
// level around the footprint's box minus that inside it, darker inside is better) moves c to
// the best place. Returns a reason, or nullptr.
const char* recentre_by_matched_filter(ImageView image, const BlurredRingGuess& guess, const Eigen::Vector2d& streak,
                                       std::vector<std::uint32_t>& integral, Eigen::Vector2d& c) {
    const Footprint tight(guess.outer_form, streak, 0.0);
    const int hx = std::max(1, static_cast<int>(0.8 * tight.half_extent.x()));
    const int hy = std::max(1, static_cast<int>(0.8 * tight.half_extent.y()));
    const int gx = hx + std::max(2, hx / 2), gy = hy + std::max(2, hy / 2);  // the surround box
    const int U = static_cast<int>(std::ceil(guess.uncertainty_px));
    const int cx = static_cast<int>(std::lround(c.x())), cy = static_cast<int>(std::lround(c.y()));
    const int x0 = cx - U - gx, y0 = cy - U - gy, x1 = cx + U + gx, y1 = cy + U + gy;
    if (x0 < 0 || y0 < 0 || x1 >= image.width || y1 >= image.height) return "ring window leaves the image";
    const int w = x1 - x0 + 2, h = y1 - y0 + 2;
    if (static_cast<std::size_t>(w) * h > integral.size()) return "ring window too large";
    for (int x = 0; x < w; ++x) integral[static_cast<std::size_t>(x)] = 0;
    for (int y = 1; y < h; ++y) {
        const std::uint8_t* row = image.row(y0 + y - 1) + x0;
        std::uint32_t run = 0;
        std::uint32_t* dst = integral.data() + static_cast<std::size_t>(y) * w;
        dst[0] = 0;
        for (int x = 1; x < w; ++x) {
            run += row[x - 1];
            dst[x] = dst[x - w] + run;
        }
    }
    auto box = [&](int ax, int ay, int bx, int by) {  // inclusive, window coordinates
        const std::uint32_t* I = integral.data();
        return double(I[(by + 1) * w + bx + 1]) - double(I[ay * w + bx + 1]) - double(I[(by + 1) * w + ax]) +
               double(I[ay * w + ax]);
    };
    const double a_in = double(2 * hx + 1) * (2 * hy + 1), a_out = double(2 * gx + 1) * (2 * gy + 1);
    double best = -1e300;
    int best_dx = 0, best_dy = 0;
    for (int dy = -U; dy <= U; ++dy)
        for (int dx = -U; dx <= U; ++dx) {
            const int px = cx + dx - x0, py = cy + dy - y0;
            const double inner = box(px - hx, py - hy, px + hx, py + hy);
            const double outer = box(px - gx, py - gy, px + gx, py + gy);
            const double r = (outer - inner) / (a_out - a_in) - inner / a_in;
            if (r > best) {
                best = r;
                best_dx = dx;
                best_dy = dy;
            }
        }
    c = Eigen::Vector2d(cx + best_dx, cy + best_dy);
    return nullptr;
}

// 1. The darkness centroid, re-centring the mask a few times; measures the background, the
// radius and the streak. Darkness counts above a floor of a fifth of the deepest: the
// background's error and the noise over the mask's many pixels then cannot inflate the
// moments. Returns a reason, or nullptr.
const char* recentre_by_darkness(RingMask& mask, const BlurredRingGuess& guess, double k2,
                                 const Eigen::Matrix2d& outer_cov, Eigen::Vector2d& c, Eigen::Vector2d& streak,
                                 double& background, BlurredRing& out) {
    for (int it = 0; it < 4; ++it) {
        const double margin = 2.0 + 0.1 * streak.norm() + (it == 0 ? 1.5 : 0.0);
        const Footprint fp(guess.outer_form, streak, margin);
        const int n = mask.collect(fp, c);
        if (n <= 0) return mask_failure(n);
        background = mask.background_of(fp, c);
        const double floor = 0.2 * mask.darkest(n, background);
        const DarknessMoments m = mask.moments(n, background, floor, c, [](int) { return true; });
        if (!(m.mass > 0.0)) return "no darkness in the ring window";
        const Eigen::Vector2d shift = m.first / m.mass;
        const Eigen::Matrix2d M = m.second / m.mass - shift * shift.transpose();
        c += shift;
        Eigen::Vector2d s;
        shape_from_moments(M, k2, outer_cov, guess.streak_px, out.radius_px, s);
        // The mask follows the measured streak only where none was expected (ACQUIRE of a
        // component whose shape gave none); a prediction is steadier than moments of a window
        // that may hold a card edge.
        if (it >= 1 && guess.streak_px.norm() < 1.0) streak = s;
        out.streak_px = s;
        if (it >= 2 && shift.norm() < 0.05) break;
    }
    return nullptr;
}

// What the point-symmetry fit leaves: the residual r(p) = I(p) − I(2c − p) per mask pixel
// (NaN where 2c − p leaves the image) in the mask's scratch, and its statistics.
struct SymmetryFit {
    int n = 0;     // mask pixels
    int used = 0;  // with a partner inside the image
    int iterations = 0;
    double sigma_r = 1.5, rms = 0.0, outliers = 0.0;
    const float* residual = nullptr;
};

// 2. Point symmetry: Gauss–Newton on r(p) = I(p) − I(2c − p). Huber weights while far, then
// Tukey's biweight, which gives pairs with a card edge or clutter smeared into one side no
// weight at all (a ring with an off-centre hole is asymmetric all round its hole instead,
// which raises the inliers' residual). Returns a reason, or nullptr.
const char* fit_point_symmetry(RingMask& mask, const Footprint& fp, Eigen::Vector2d& c, SymmetryFit& fit) {
    int n = mask.collect(fp, c);
    if (n <= 0) return mask_failure(n);
    ImageView image = mask.image();
    Eigen::Vector2d mask_centre = c;
    float* res = mask.scratch();
    float* gus = res + n;
    float* gvs = gus + n;
    int it = 0, used = 0;
    constexpr int kHuberIterations = 3, kMaxIterations = 12;
    for (; it < kMaxIterations; ++it) {
        if ((c - mask_centre).norm() > 0.5) {
            n = mask.collect(fp, c);
            if (n <= 0) return "ring window leaves the image";
            mask_centre = c;
            gus = res + n;
            gvs = gus + n;
        }
        used = 0;
        for (int i = 0; i < n; ++i) {
            float v, gu, gv;
            if (!sample_grad(image, 2.0 * c.x() - mask.x(i), 2.0 * c.y() - mask.y(i), v, gu, gv)) {
                res[i] = NAN;
                continue;
            }
            res[i] = static_cast<float>(mask.pixel(i)) - v;
            gus[i] = gu;
            gvs[i] = gv;
            ++used;
        }
        if (used < n / 2) return "ring window leaves the image";
        if (it == 0 || it == kHuberIterations) {
            float* tmp = gvs + n;
            int m = 0;
            for (int i = 0; i < n; ++i)
                if (!std::isnan(res[i])) tmp[m++] = std::abs(res[i]);
            fit.sigma_r = std::max(1.5, 1.4826 * median_of(tmp, m));
        }
        const bool tukey = it >= kHuberIterations;
        const double huber = 2.5 * fit.sigma_r, tukey_c = 4.685 * fit.sigma_r;
        Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
        Eigen::Vector2d b = Eigen::Vector2d::Zero();
        double sum_w = 0.0, sum_wr2 = 0.0;
        int out_count = 0;
        for (int i = 0; i < n; ++i) {
            const double r = res[i];
            if (std::isnan(r)) continue;
            double w;
            if (tukey) {
                const double u = r / tukey_c;
                w = std::abs(u) < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
                if (w == 0.0) ++out_count;
            } else {
                w = std::abs(r) <= huber ? 1.0 : huber / std::abs(r);
            }
            // d r / d c = −2 ∇I(2c − p)
            const Eigen::Vector2d J(-2.0 * gus[i], -2.0 * gvs[i]);
            A += w * J * J.transpose();
            b += w * J * r;
            sum_w += w;
            sum_wr2 += w * r * r;
        }
        fit.rms = std::sqrt(sum_wr2 / std::max(1.0, sum_w));
        fit.outliers = double(out_count) / std::max(1, used);
        if (std::abs(A.determinant()) < 1e-9) return "ring window has no edges";
        const Eigen::Vector2d delta = -A.inverse() * b;
        const double step = delta.norm();
        c += step > 2.0 ? Eigen::Vector2d(delta * (2.0 / step)) : delta;
        if (tukey && step < 0.005) break;
    }
    fit.n = n;
    fit.used = used;
    fit.iterations = it;
    fit.residual = res;
    return nullptr;
}

// The symmetry judged without robust weights over the ring's own footprint (half a pixel
// beyond its smeared outer edge): an off-centre hole is asymmetric there and cannot hide
// among down-weighted pairs; a card edge smeared in from outside mostly stays outside it.
double tight_symmetry_rms(const RingMask& mask, const SymmetryFit& fit, const BlurredRingGuess& guess,
                          const Eigen::Vector2d& streak, const Eigen::Vector2d& c) {
    const Footprint tight(guess.outer_form, streak, 0.5);
    double sum = 0.0;
    int m = 0;
    for (int i = 0; i < fit.n; ++i) {
        if (std::isnan(fit.residual[i])) continue;
        if (!tight.inside(mask.offset(i, c))) continue;
        sum += double(fit.residual[i]) * fit.residual[i];
        ++m;
    }
    return m > 0 ? std::sqrt(sum / m) : INFINITY;
}

// The darkness at the centre against the band's at ±(R+r)/2 across the streak (a dot is
// darkest at its centre, a ring in its band).
double hole_ratio_of(const RingMask& mask, int n, const BlurredRingGuess& guess, const Eigen::Vector2d& c,
                     double background, const Eigen::Vector2d& streak_px) {
    ImageView image = mask.image();
    const Eigen::Vector2d across =
        streak_px.norm() > 1.0 ? Eigen::Vector2d(-streak_px.y(), streak_px.x()).normalized() : Eigen::Vector2d::UnitX();
    double band = 0.0, centre_dark = 0.0;
    for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d dir = k == 0 ? across : Eigen::Vector2d(-across.y(), across.x());
        if (k == 1 && streak_px.norm() > 1.0) break;  // along a streak the band is smeared over the hole
        const double rho = 1.0 / std::sqrt(dir.dot(guess.outer_form * dir));
        const double at = 0.5 * (1.0 + guess.inner_over_outer) * rho;
        for (int s = -1; s <= 1; s += 2)
            band += background - sample(image, c.x() + s * at * dir.x(), c.y() + s * at * dir.y());
        centre_dark += 2.0 * (background - sample(image, c.x(), c.y()));
    }
    double ratio = band > 0.0 ? centre_dark / band : INFINITY;
    if (streak_px.norm() <= 2.0) {
        // Not smeared: the means over the hole's core and the band's middle, less noisy than
        // single samples (small, faint rings).
        double core = background - sample(image, c.x(), c.y()), ring_band = 0.0;
        int n_core = 1, n_band = 0;
        const double core_limit = 0.7 * guess.inner_over_outer, band_lo = 0.5 * (1.0 + guess.inner_over_outer) - 0.15;
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d q = mask.offset(i, c);
            const double rho = std::sqrt(q.dot(guess.outer_form * q));
            const double v = background - mask.pixel(i);
            if (rho < core_limit) {
                core += v;
                ++n_core;
            } else if (rho >= band_lo && rho <= band_lo + 0.3) {
                ring_band += v;
                ++n_band;
            }
        }
        if (n_band > 0 && ring_band > 0.0) ratio = (core / n_core) / (ring_band / n_band);
    }
    return ratio;
}

}  // namespace

int card_edges_px(const CameraModel& cam, const TargetModel& target, const Transform& T, int i,
                  const Eigen::Vector2d& predicted, std::array<CardEdge, 4>& edges) {
    Eigen::Vector2d lo, hi;
    target.centres_rectangle_mm(target.card_margin_mm, lo, hi);
    const Eigen::Vector3d& P = target.points_mm[static_cast<std::size_t>(i)];
    const Eigen::Vector2d shift = predicted - cam.project(T * P);
    constexpr double kAlongMm = 5.0;
    // Each edge: a point on it beside the ring and its direction, in the target plane.
    const std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 4> on_edge{{
        {Eigen::Vector3d(P.x(), lo.y(), 0.0), Eigen::Vector3d::UnitX()},
        {Eigen::Vector3d(P.x(), hi.y(), 0.0), Eigen::Vector3d::UnitX()},
        {Eigen::Vector3d(lo.x(), P.y(), 0.0), Eigen::Vector3d::UnitY()},
        {Eigen::Vector3d(hi.x(), P.y(), 0.0), Eigen::Vector3d::UnitY()},
    }};
    for (std::size_t k = 0; k < on_edge.size(); ++k) {
        const Eigen::Vector2d a = cam.project(T * (on_edge[k].first - kAlongMm * on_edge[k].second)) + shift;
        const Eigen::Vector2d b = cam.project(T * (on_edge[k].first + kAlongMm * on_edge[k].second)) + shift;
        Eigen::Vector2d n(a.y() - b.y(), b.x() - a.x());
        if (!a.allFinite() || !b.allFinite() || !(n.norm() > 1e-6)) return 0;
        n.normalize();
        if (n.dot(predicted - a) < 0.0) n = -n;
        edges[k] = CardEdge{n, n.dot(a)};
    }
    return 4;
}

BlurredRingMeter::BlurredRingMeter(int max_pixels) {
    mask_x_.resize(static_cast<std::size_t>(max_pixels));
    mask_y_.resize(static_cast<std::size_t>(max_pixels));
    values_.resize(static_cast<std::size_t>(4 * max_pixels + 4096));
    integral_.resize(static_cast<std::size_t>(4 * max_pixels));
}

bool BlurredRingMeter::measure(ImageView image, const BlurredRingGuess& guess, const BlurredRingLimits& limits,
                               BlurredRing& out) {
    reason_ = "";
    out = BlurredRing{};
    auto refuse = [&](const char* reason) {
        reason_ = reason;
        return false;
    };
    Eigen::Vector2d c = guess.centre_px;
    Eigen::Vector2d streak = guess.streak_px;
    const double k2 = guess.inner_over_outer * guess.inner_over_outer;
    // Filled-outer-ellipse covariance (a uniform ellipse: semi-axes² / 4).
    const Eigen::Matrix2d outer_cov = 0.25 * guess.outer_form.inverse();
    const double ring_area = std::numbers::pi / std::sqrt(guess.outer_form.determinant()) * (1.0 - k2);
    RingMask mask(image, mask_x_, mask_y_, values_);
    mask.keep_off_card_edges(guess);

    if (guess.uncertainty_px > 1.5)
        if (const char* why = recentre_by_matched_filter(image, guess, streak, integral_, c)) return refuse(why);
    double background = 0.0;
    if (const char* why = recentre_by_darkness(mask, guess, k2, outer_cov, c, streak, background, out))
        return refuse(why);
    SymmetryFit sym;
    if (const char* why =
            fit_point_symmetry(mask, Footprint(guess.outer_form, streak, 1.5 + 0.1 * streak.norm()), c, sym))
        return refuse(why);
    if (!c.allFinite() || (c - guess.centre_px).norm() > guess.uncertainty_px + 0.5 * guess.streak_px.norm() + 3.0)
        return refuse("symmetry centre far from the prediction");
    const int n = sym.n;
    {
        // The streak again, from the moments of the symmetric pairs' darkness (the inliers).
        const double tukey_c = 4.685 * sym.sigma_r;
        const double floor = 0.2 * mask.darkest(n, background);
        const DarknessMoments m = mask.moments(n, background, floor, c, [&](int i) {
            return !(std::isnan(sym.residual[i]) || std::abs(sym.residual[i]) >= tukey_c);
        });
        if (m.mass > 0.0) {
            const Eigen::Vector2d m1 = m.first / m.mass;
            shape_from_moments(m.second / m.mass - m1 * m1.transpose(), k2, outer_cov, guess.streak_px, out.radius_px,
                               out.streak_px);
        }
    }
    // Cut by the card's edges, the moments lose the streak's ends: the expected streak stands.
    if (mask.left_out() > 0 && guess.streak_px.norm() > 1.0) out.streak_px = guess.streak_px;
    out.outlier_fraction = sym.outliers;
    const double tight_rms = tight_symmetry_rms(mask, sym, guess, streak, c);

    // 3. The checks (the residuals' scratch is reused for the darkness).
    float* d = mask.scratch();
    double mass = 0.0;
    for (int i = 0; i < n; ++i) {
        d[i] = static_cast<float>(background - mask.pixel(i));
        mass += d[i];
    }
    std::nth_element(d, d + (9 * n) / 10, d + n);
    const double depth = d[(9 * n) / 10];
    out.centre_px = c;
    out.background = background;
    out.darkness = depth;
    out.asymmetry = depth > 0.0 ? std::max(sym.rms, tight_rms) / depth : INFINITY;
    // Near a card edge part of the ring is left out: its area counts as much less.
    const double kept = static_cast<double>(n) / std::max(1, n + mask.left_out());
    out.mass_ratio = depth > 0.0 ? mass / (depth * ring_area * kept) : 0.0;
    out.iterations = sym.iterations;
    out.pixels = n;
    out.pixels_left_out = mask.left_out();
    out.hole_ratio = hole_ratio_of(mask, n, guess, c, background, out.streak_px);
    if (!(kept >= limits.min_kept_fraction)) return refuse("ring smeared into the card's edges");
    if (!(depth >= limits.min_darkness)) return refuse("ring too faint");
    if (!(out.asymmetry <= limits.max_asymmetry)) return refuse("ring window not point-symmetric");
    if (!(out.outlier_fraction <= limits.max_outlier_fraction)) return refuse("ring window not point-symmetric");
    if (!(out.hole_ratio <= limits.max_hole_ratio)) return refuse("no hole (a dot, not a ring)");
    if (!(out.mass_ratio >= limits.min_mass_ratio &&
          out.mass_ratio <= limits.max_mass_ratio + 0.1 * out.streak_px.norm()))
        return refuse("ring darkness does not match its size");
    return true;
}

}  // namespace teleaid
