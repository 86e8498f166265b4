#include "teleaid/vision/ring_model_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace teleaid {

namespace {

constexpr int kParams = 11;
constexpr int kMaxIterations = 12;  // from a guess within a pixel and a few tenths in size
constexpr int kMaxRefineIterations = 8;
using Vector = Eigen::Matrix<double, kParams, 1>;
using Matrix = Eigen::Matrix<double, kParams, kParams>;
// θ: centre (2), outer form Q = [[qa, qb], [qb, qc]] (3), k, σ, B, D, slope (2).
enum Index { kCx, kCy, kQa, kQb, kQc, kK, kSigma, kB, kD, kGx, kGy };

constexpr double kInvSqrt2 = 0.70710678118654752440;
constexpr double kInvSqrt2Pi = 0.39894228040143267794;

// A unit-σ Gaussian's mass inside a disk of radius A at distance v from its centre: the image of
// a blurred disk. The edge function Φ(A − v) is this only for large disks; a hole 2 px across
// under 1.3 px of blur is half as bright at its centre as Φ says. Tabulated once, bilinear.
class BlurredDiskTable {
public:
    static constexpr double kStep = 0.1, kMaxA = 16.0, kMaxV = 20.0;
    static constexpr int kNa = 161, kNv = 201;

    BlurredDiskTable() : table_(static_cast<std::size_t>(kNa) * kNv) {
        // y = A sin θ removes the square root's singularity; Gauss–Legendre in θ.
        constexpr int kNodes = 48;
        double node[kNodes], weight[kNodes];
        gauss_legendre(kNodes, node, weight);
        for (int ia = 0; ia < kNa; ++ia) {
            const double A = ia * kStep;
            for (int iv = 0; iv < kNv; ++iv) {
                const double v = iv * kStep;
                double sum = 0.0;
                for (int q = 0; q < kNodes && A > 0.0; ++q) {
                    const double th = 0.5 * std::numbers::pi * node[q];
                    const double y = A * std::sin(th), half_chord = A * std::cos(th);
                    const double across = 0.5 * std::erfc(-(half_chord - v) * kInvSqrt2) -
                                          0.5 * std::erfc(-(-half_chord - v) * kInvSqrt2);
                    sum += weight[q] * kInvSqrt2Pi * std::exp(-0.5 * y * y) * across * half_chord;
                }
                table_[static_cast<std::size_t>(ia) * kNv + iv] = 0.5 * std::numbers::pi * sum;
            }
        }
    }

    // The mass and its derivatives in A and v.
    void lookup(double A, double v, double& value, double& dA, double& dv) const {
        if (A >= kMaxA || v >= kMaxV) {  // a large disk, or far outside a small one: the edge function
            value = 0.5 * std::erfc(-(A - v) * kInvSqrt2);
            dA = kInvSqrt2Pi * std::exp(-0.5 * (A - v) * (A - v));
            dv = -dA;
            return;
        }
        const double fa = std::max(0.0, A) / kStep, fv = std::max(0.0, v) / kStep;
        const int ia = std::min(kNa - 2, static_cast<int>(fa)), iv = std::min(kNv - 2, static_cast<int>(fv));
        const double ta = fa - ia, tv = fv - iv;
        const double* r0 = table_.data() + static_cast<std::size_t>(ia) * kNv + iv;
        const double* r1 = r0 + kNv;
        const double c00 = r0[0], c01 = r0[1], c10 = r1[0], c11 = r1[1];
        value = (1 - ta) * ((1 - tv) * c00 + tv * c01) + ta * ((1 - tv) * c10 + tv * c11);
        dA = ((1 - tv) * (c10 - c00) + tv * (c11 - c01)) / kStep;
        dv = ((1 - ta) * (c01 - c00) + ta * (c11 - c10)) / kStep;
    }

private:
    static void gauss_legendre(int n, double* x, double* w) {
        for (int i = 0; i < n; ++i) {
            double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), pp = 0.0;
            for (int it = 0; it < 100; ++it) {
                double p1 = 1.0, p2 = 0.0;
                for (int j = 1; j <= n; ++j) {
                    const double p3 = p2;
                    p2 = p1;
                    p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
                }
                pp = n * (z * p1 - p2) / (z * z - 1.0);
                const double dz = p1 / pp;
                z -= dz;
                if (std::abs(dz) < 1e-15) break;
            }
            x[i] = z;
            w[i] = 2.0 / ((1.0 - z * z) * pp * pp);
        }
    }
    std::vector<double> table_;
};

const BlurredDiskTable& blurred_disk() {
    static const BlurredDiskTable table;
    return table;
}

struct Pixel {
    double model = 0.0;
    double P = 0.0;  // the ring's coverage: outer disk − hole
    double dP[7]{};  // ∂P/∂(cx, cy, qa, qb, qc, k, σ)
};

// The model at one pixel, with ∂P when `with_jacobian`. The ellipse is treated, along each
// direction from the centre, as the circle through its boundary there (radius h), which is
// exact for a circle and close for the target's ellipses at these sizes.
void evaluate(const Vector& t, double px, double py, bool with_jacobian, Pixel& out) {
    const double x = px - t[kCx], y = py - t[kCy];
    const double qx = t[kQa] * x + t[kQb] * y, qy = t[kQb] * x + t[kQc] * y;
    const double rho2 = x * qx + y * qy;
    const double rho = std::sqrt(std::max(rho2, 0.0));
    const double n = std::sqrt(qx * qx + qy * qy);
    const bool at_centre = rho < 1e-9 || n < 1e-12;
    const double h = at_centre ? 1.0 / std::sqrt(0.5 * (t[kQa] + t[kQc])) : rho / n;
    const double s = t[kSigma], k = t[kK];
    const double v = rho * h / s, Ao = h / s, Ai = k * h / s;
    double Co, dCo_dA, dCo_dv, Ci, dCi_dA, dCi_dv;
    const BlurredDiskTable& table = blurred_disk();
    table.lookup(Ao, v, Co, dCo_dA, dCo_dv);
    table.lookup(Ai, v, Ci, dCi_dA, dCi_dv);
    out.P = Co - Ci;
    out.model = t[kB] + t[kGx] * x + t[kGy] * y - t[kD] * out.P;
    if (!with_jacobian) return;
    const double dP_dh = (dCo_dA - k * dCi_dA) / s + (dCo_dv - dCi_dv) * rho / s;
    const double dP_drho = (dCo_dv - dCi_dv) * h / s;
    out.dP[5] = -dCi_dA * h / s;
    out.dP[6] = -(dCo_dA * Ao - dCi_dA * Ai + (dCo_dv - dCi_dv) * v) / s;
    if (at_centre) {
        for (int j = 0; j < 5; ++j) out.dP[j] = 0.0;
        return;
    }
    // ∂(Qx)/∂θ for θ = cx, cy, qa, qb, qc (x = p − c), and ∂ρ/∂θ from ρ² = xᵀQx.
    const double dqx[5] = {-t[kQa], -t[kQb], x, y, 0.0};
    const double dqy[5] = {-t[kQb], -t[kQc], 0.0, x, y};
    const double drho[5] = {-qx / rho, -qy / rho, 0.5 * x * x / rho, x * y / rho, 0.5 * y * y / rho};
    for (int j = 0; j < 5; ++j) {
        const double dn = (qx * dqx[j] + qy * dqy[j]) / n;
        const double dh = drho[j] / n - rho * dn / (n * n);
        out.dP[j] = dP_dh * dh + dP_drho * drho[j];
    }
}

double huber_weight(double r, double c) { return std::abs(r) <= c ? 1.0 : c / std::abs(r); }
double huber_loss(double r, double c) { return std::abs(r) <= c ? r * r : 2.0 * c * std::abs(r) - c * c; }

// Keeps θ where the model means something: a positive-definite ellipse near the guessed size,
// k and σ in range.
void project(Vector& t, double r0) {
    Eigen::Matrix2d Q;
    Q << t[kQa], t[kQb], t[kQb], t[kQc];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(Q);
    Eigen::Vector2d l = es.eigenvalues();
    const double lo = 1.0 / (3.0 * r0 * 3.0 * r0), hi = 1.0 / (0.35 * r0 * 0.35 * r0);
    l = l.cwiseMax(lo).cwiseMin(hi);
    Q = es.eigenvectors() * l.asDiagonal() * es.eigenvectors().transpose();
    t[kQa] = Q(0, 0);
    t[kQb] = Q(0, 1);
    t[kQc] = Q(1, 1);
    t[kK] = std::clamp(t[kK], 0.0, 0.95);
    t[kSigma] = std::clamp(t[kSigma], 0.3, 2.5 * r0);
    t[kD] = std::clamp(t[kD], 0.5, 255.0);
}

struct LmResult {
    double cost = 0.0;
    Matrix H = Matrix::Identity();  // JᵀWJ at the last linearisation
    int iterations = 0;
    bool converged = false;
};

// Levenberg–Marquardt from `t` over the window's pixels (Huber cost), k held where !k_free.
LmResult minimise(const std::vector<float>& xs, const std::vector<float>& ys, const std::vector<float>& values,
                  Vector& t, bool k_free, double r0, double huber_c, int max_iterations) {
    const int N = static_cast<int>(values.size());
    auto cost_at = [&](const Vector& th) {
        double c = 0.0;
        Pixel px;
        for (int i = 0; i < N; ++i) {
            evaluate(th, xs[i], ys[i], false, px);
            c += huber_loss(px.model - values[i], huber_c);
        }
        return c;
    };
    LmResult res;
    Matrix& H = res.H;
    Vector g;
    double lambda = 1e-3;
    res.cost = cost_at(t);
    for (; res.iterations < max_iterations && !res.converged; ++res.iterations) {
        H.setZero();
        g.setZero();
        Pixel px;
        Vector J;
        for (int i = 0; i < N; ++i) {
            evaluate(t, xs[i], ys[i], true, px);
            const double r = px.model - values[i];
            const double w = huber_weight(r, huber_c);
            for (int j = 0; j < 7; ++j) J[j] = -t[kD] * px.dP[j];
            J[kCx] -= t[kGx];  // the slope is about the centre
            J[kCy] -= t[kGy];
            if (!k_free) J[kK] = 0.0;
            J[kB] = 1.0;
            J[kD] = -px.P;
            J[kGx] = xs[i] - t[kCx];
            J[kGy] = ys[i] - t[kCy];
            for (int a = 0; a < kParams; ++a) {
                const double wa = w * J[a];
                g[a] += wa * r;
                for (int b = 0; b <= a; ++b) H(a, b) += wa * J[b];
            }
        }
        for (int a = 0; a < kParams; ++a)
            for (int b = 0; b < a; ++b) H(b, a) = H(a, b);
        if (!k_free) H(kK, kK) = 1.0;
        bool stepped = false;
        while (lambda < 1e8) {
            Matrix A = H;
            A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
            const Vector step = A.ldlt().solve(-g);
            if (!step.allFinite()) {
                lambda *= 10.0;
                continue;
            }
            // A trust region: the model is far from linear beyond a pixel or a quarter of the size.
            const double q_change = std::max({std::abs(step[kQa]) / t[kQa], std::abs(step[kQc]) / t[kQc],
                                              std::abs(step[kQb]) / std::sqrt(t[kQa] * t[kQc])});
            if (step[kCx] * step[kCx] + step[kCy] * step[kCy] > 1.0 || q_change > 0.25 ||
                std::abs(step[kSigma]) > 0.5 * t[kSigma] + 0.2 || std::abs(step[kK]) > 0.15) {
                lambda *= 4.0;
                continue;
            }
            Vector next = t + step;
            project(next, r0);
            const double next_cost = cost_at(next);
            if (next_cost < res.cost) {
                // Converged at a thousandth of the noise in cost, or a hundredth of a pixel.
                const double centre_move2 =
                    (next[kCx] - t[kCx]) * (next[kCx] - t[kCx]) + (next[kCy] - t[kCy]) * (next[kCy] - t[kCy]);
                res.converged = res.cost - next_cost < 1e-3 * res.cost / N ||
                                (centre_move2 < 1e-4 && res.cost - next_cost < 1e-4 * res.cost);
                t = next;
                res.cost = next_cost;
                lambda = std::max(1e-7, lambda / 3.0);
                stepped = true;
                break;
            }
            lambda *= 4.0;
        }
        if (!stepped) res.converged = true;  // no step lowers the cost: at the minimum
    }
    return res;
}

}  // namespace

void ring_template(double radius_px, double k, double blur_px, int half, std::vector<float>& out) {
    const int n = 2 * half + 1;
    out.assign(static_cast<std::size_t>(n) * n, 0.0f);
    const double s = std::max(0.3, blur_px);
    const BlurredDiskTable& table = blurred_disk();
    for (int y = -half; y <= half; ++y)
        for (int x = -half; x <= half; ++x) {
            const double v = std::sqrt(double(x * x + y * y)) / s;
            double co, ci, da, dv;
            table.lookup(radius_px / s, v, co, da, dv);
            table.lookup(k * radius_px / s, v, ci, da, dv);
            out[static_cast<std::size_t>(y + half) * n + (x + half)] = static_cast<float>(co - ci);
        }
}

RingModelFitter::RingModelFitter(int max_pixels) {
    x_.reserve(static_cast<std::size_t>(max_pixels));
    y_.reserve(static_cast<std::size_t>(max_pixels));
    value_.reserve(static_cast<std::size_t>(max_pixels));
    (void)blurred_disk();  // built here, not in the first frame's time budget
}

namespace {

// The window's pixels (a disk of window_radius about centre_px) into xs, ys (relative to it)
// and values; the mean grey level of its border and of the ring's band (guess radius r0).
void gather_window(ImageView image, const Eigen::Vector2d& centre_px, double window_radius, double r0,
                   std::vector<float>& x_, std::vector<float>& y_, std::vector<float>& value_, double& background,
                   double& band) {
    const int half = static_cast<int>(std::ceil(window_radius));
    const int cu = static_cast<int>(std::lround(centre_px.x())), cv = static_cast<int>(std::lround(centre_px.y()));
    x_.clear();
    y_.clear();
    value_.clear();
    double border_sum = 0.0, band_sum = 0.0;
    int border_n = 0, band_n = 0;
    for (int v = cv - half; v <= cv + half; ++v) {
        const std::uint8_t* row = image.row(v);
        for (int u = cu - half; u <= cu + half; ++u) {
            const double x = u - centre_px.x(), y = v - centre_px.y();
            const double r = std::hypot(x, y);
            if (r > window_radius) continue;
            x_.push_back(static_cast<float>(x));
            y_.push_back(static_cast<float>(y));
            value_.push_back(row[u]);
            if (r > window_radius - 1.5) {
                border_sum += row[u];
                ++border_n;
            } else if (r > 0.55 * r0 && r < 0.95 * r0) {
                band_sum += row[u];
                ++band_n;
            }
        }
    }
    background = border_sum / std::max(1, border_n);
    band = band_sum / std::max(1, band_n);
}

// Drops the pixels beyond the ring's blurred reach that the model t misses by more than the
// noise allows (the card's edge, clutter); true where enough went that the fit should run again.
bool drop_rim_outliers(const Vector& t, double noise, std::vector<float>& x_, std::vector<float>& y_,
                       std::vector<float>& value_) {
    Pixel px;
    std::size_t kept = 0;
    const double reach = 1.0 + 2.0 * t[kSigma] * std::sqrt(std::max(t[kQa], t[kQc]));
    for (std::size_t i = 0; i < value_.size(); ++i) {
        evaluate(t, x_[i], y_[i], false, px);
        const double x = x_[i] - t[kCx], y = y_[i] - t[kCy];
        const double rho = std::sqrt(std::max(0.0, t[kQa] * x * x + 2.0 * t[kQb] * x * y + t[kQc] * y * y));
        if (rho > reach && std::abs(px.model - value_[i]) > 2.5 * noise) continue;
        x_[kept] = x_[i];
        y_[kept] = y_[i];
        value_[kept] = value_[i];
        ++kept;
    }
    if (kept + value_.size() / 50 >= value_.size()) return false;
    x_.resize(kept);
    y_.resize(kept);
    value_.resize(kept);
    return true;
}

}  // namespace

bool RingModelFitter::fit(ImageView image, const RingModelGuess& guess, const RingModelLimits& limits, RingModel& out) {
    out = RingModel{};
    reason_ = "";
    const double r0 = std::max(1.5, guess.radius_px);
    const int cu = static_cast<int>(std::lround(guess.centre_px.x())),
              cv = static_cast<int>(std::lround(guess.centre_px.y()));
    // The ring, its blur and a little card around it: a disk, since the card's own edge may
    // pass a ring diameter away (the target's margins are narrow).
    double window_radius = 1.35 * r0 + 2.5;
    int half = static_cast<int>(std::ceil(window_radius));
    while ((2 * half + 1) * (2 * half + 1) > static_cast<int>(x_.capacity())) window_radius = --half;
    if (half < 4) {
        reason_ = "ring model window too small";
        return false;
    }
    if (cu - half < 0 || cv - half < 0 || cu + half >= image.width || cv + half >= image.height) {
        reason_ = "ring model window leaves the image";
        return false;
    }
    double background = 0.0, band = 0.0;
    gather_window(image, guess.centre_px, window_radius, r0, x_, y_, value_, background, band);
    Vector t = Vector::Zero();
    t[kQa] = t[kQc] = 1.0 / (r0 * r0);
    t[kK] = guess.inner_over_outer;
    t[kSigma] = 1.0;
    t[kB] = background;
    t[kD] = std::max(3.0, t[kB] - band);
    const double noise = std::max(1.0, guess.noise_sigma);
    const double huber_c = 2.5 * noise;

    LmResult ring = minimise(x_, y_, value_, t, /*k_free=*/false, r0, huber_c, kMaxIterations);
    // The card's own edge or clutter at the window's rim, blurred in: pixels outside the ring
    // that the model misses by more than the noise allows leave, and the fit runs again.
    if (drop_rim_outliers(t, noise, x_, y_, value_))
        ring = minimise(x_, y_, value_, t, /*k_free=*/false, r0, huber_c, kMaxRefineIterations);
    out.iterations = ring.iterations;
    const int N = static_cast<int>(value_.size());
    out.pixels = N;
    if (!t.allFinite()) {
        reason_ = "ring model fit diverged";
        return false;
    }
    out.centre_px = guess.centre_px + Eigen::Vector2d(t[kCx], t[kCy]);
    if (std::hypot(t[kCx], t[kCy]) > guess.uncertainty_px) {
        reason_ = "ring model centre far from the guess";
        return false;
    }
    if (!ring.converged) {
        reason_ = "ring model fit did not converge";
        return false;
    }

    // Quality and uncertainty at the solution (H is from the last linearisation, close enough).
    double sse = 0.0, energy = 0.0;
    int inliers = 0;
    {
        Pixel px;
        for (int i = 0; i < N; ++i) {
            evaluate(t, x_[i], y_[i], false, px);
            const double r = px.model - value_[i];
            energy += px.P * px.P;
            if (std::abs(r) <= huber_c) {
                sse += r * r;
                ++inliers;
            }
        }
    }
    out.rms_residual = std::sqrt(sse / std::max(1, inliers));
    out.background = t[kB];
    out.darkness = t[kD];
    out.blur_sigma_px = t[kSigma];
    out.darkness_snr = t[kD] * std::sqrt(energy) / noise;
    const double dof = std::max(1, N - kParams);
    const double s2 = std::max(noise * noise, sse / dof);
    const Matrix cov = ring.H.ldlt().solve(Matrix::Identity()) * s2;
    if (!cov.allFinite()) {
        reason_ = "ring model fit is degenerate";
        return false;
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> ce(cov.block<2, 2>(0, 0));
    out.centre_sigma_px = std::sqrt(std::max(0.0, ce.eigenvalues()(1)));
    Eigen::Matrix2d Q;
    Q << t[kQa], t[kQb], t[kQb], t[kQc];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> qe(Q);
    out.outer.centre = out.centre_px;
    out.outer.semi_major = 1.0 / std::sqrt(qe.eigenvalues()(0));
    out.outer.semi_minor = 1.0 / std::sqrt(qe.eigenvalues()(1));
    out.outer.angle = std::atan2(qe.eigenvectors()(1, 0), qe.eigenvectors()(0, 0));

    if (out.darkness < limits.min_darkness || out.darkness_snr < limits.min_darkness_snr) {
        reason_ = "ring model too faint";
        return false;
    }
    if (out.rms_residual > limits.max_residual_over_noise * noise) {
        reason_ = "ring model does not fit the pixels";
        return false;
    }
    if (out.centre_sigma_px > limits.max_centre_sigma_px) {
        reason_ = "ring model centre uncertain";
        return false;
    }
    if (out.outer.semi_minor < limits.min_axis_ratio * out.outer.semi_major) {
        reason_ = "ring model too oblique";
        return false;
    }
    if (out.blur_sigma_px > limits.max_blur_over_radius * out.outer.semi_major) {
        reason_ = "ring model blurred past its hole";
        return false;
    }
    // The CCC's signature is its hole: how much worse a dark disk explains the window.
    Vector disk = t;
    disk[kK] = 0.0;
    const LmResult dot = minimise(x_, y_, value_, disk, /*k_free=*/false, r0, huber_c, kMaxRefineIterations);
    out.hole_snr = std::sqrt(std::max(0.0, dot.cost - ring.cost)) / noise;
    if (out.hole_snr < limits.min_hole_snr) {
        reason_ = "ring model's hole is not seen";
        return false;
    }
    return true;
}

// ---- TargetRingsFitter ----

namespace {

constexpr int kPoseParams = 6;  // rotation vector (applied on the left), translation mm
constexpr int kRingParams = 4;  // B, D, gx, gy
// Last, each ring's own centre offset from where the pose puts it (the check, not the model).
constexpr int kOffsetBase = kPoseParams + 1 + kRingParams * kTargetPoints;
constexpr int kJointParams = kOffsetBase + 2 * kTargetPoints;
constexpr int kSigmaIndex = kPoseParams;
using JointVector = Eigen::Matrix<double, kJointParams, 1>;
using JointMatrix = Eigen::Matrix<double, kJointParams, kJointParams>;
constexpr int kMaxJointIterations = 20;
constexpr int kLightIterations = 6;
constexpr int kRingOffsetIterations = 8;
// The parameters one pixel's model depends on: the pose, σ, its ring's light and its ring's offset.
constexpr int kPixelParams = kPoseParams + 1 + kRingParams + 2;

// θ's index of ring i's background B (then D, gx, gy), and of its centre offset (x, then y).
constexpr int light_index(int ring) { return kPoseParams + 1 + kRingParams * ring; }
constexpr int offset_index(int ring) { return kOffsetBase + 2 * ring; }

struct RingGeometry {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // distorted image, px
    Eigen::Matrix2d Q = Eigen::Matrix2d::Identity();   // outer form: xᵀQx = 1 on the outer edge
    Eigen::Matrix2d J = Eigen::Matrix2d::Identity();   // px per mm of the target plane about the centre
};
using RingGeometries = std::array<RingGeometry, kTargetPoints>;
using PerRing = std::array<double, kTargetPoints>;

Transform apply_pose_step(const Transform& T, const double* d) {
    Transform out = T;
    const Eigen::Vector3d w(d[0], d[1], d[2]);
    const double angle = w.norm();
    if (angle > 0.0) out.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() * T.linear();
    out.translation() += Eigen::Vector3d(d[3], d[4], d[5]);
    return out;
}

// The ring's image under T: its centre through the lens, its shape from the local affine
// map of the target plane (exact enough for rings a few pixels across).
bool ring_geometry(const CameraModel& camera, const Transform& T, const Eigen::Vector3d& P, double radius_mm,
                   RingGeometry& out) {
    const double h = 0.25 * radius_mm;
    const Eigen::Vector3d pc = T * P;
    if (!(pc.z() > 1.0)) return false;
    out.centre = camera.project(pc);
    const Eigen::Vector2d du =
        (camera.project(T * (P + Eigen::Vector3d(h, 0, 0))) - camera.project(T * (P - Eigen::Vector3d(h, 0, 0)))) /
        (2 * h);
    const Eigen::Vector2d dv =
        (camera.project(T * (P + Eigen::Vector3d(0, h, 0))) - camera.project(T * (P - Eigen::Vector3d(0, h, 0)))) /
        (2 * h);
    Eigen::Matrix2d& J = out.J;
    J.col(0) = du;
    J.col(1) = dv;
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) return false;
    out.Q = (J * J.transpose()).inverse() / (radius_mm * radius_mm);
    return out.centre.allFinite() && out.Q.allFinite();
}

EllipseParams outer_ellipse(const RingGeometry& g) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> qe(g.Q);
    EllipseParams e;
    e.centre = g.centre;
    e.semi_major = 1.0 / std::sqrt(qe.eigenvalues()(0));
    e.semi_minor = 1.0 / std::sqrt(qe.eigenvalues()(1));
    e.angle = std::atan2(qe.eigenvectors()(1, 0), qe.eigenvectors()(0, 0));
    return e;
}

constexpr float kSaturatedGrey = 255.0f;
// A ring whose window is clipped this much has a background known only from below (see
// light_disagreement).
constexpr double kMaxClippedForContrast = 0.3;

// Gathers each ring's window (a disk a little larger than the ring) into `pixels`, and a first
// light for each ring into θ: B from the window's border, D from the band against it. The
// card's edge may pass just beyond a ring (its margin is not known, only that the ring is on
// the card): pixels whose plane point lies outside the rings' rectangle, grown by a ring
// radius, are not the ring's and not its background. Returns a reason, or nullptr.
const char* gather_ring_windows(ImageView image, const TargetModel& target, const RingGeometries& g0,
                                RingWindowPixels& pixels, std::array<Eigen::Vector2i, kTargetPoints>& window_centre,
                                JointVector& theta) {
    Eigen::Vector2d rect_lo, rect_hi;
    target.centres_rectangle_mm(target.ring_outer_radius_mm(), rect_lo, rect_hi);
    pixels.x.clear();
    pixels.y.clear();
    pixels.value.clear();
    pixels.ring.clear();
    for (int i = 0; i < kTargetPoints; ++i) {
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(g0[i].Q);
        const double r_major = 1.0 / std::sqrt(std::max(1e-12, es.eigenvalues()(0)));
        const double window_radius = std::min(20.0, 1.2 * r_major + 3.5);
        const int half = static_cast<int>(std::ceil(window_radius));
        const int cu = static_cast<int>(std::lround(g0[i].centre.x())),
                  cv = static_cast<int>(std::lround(g0[i].centre.y()));
        if (cu - half < 0 || cv - half < 0 || cu + half >= image.width || cv + half >= image.height)
            return "target rings: a ring's window leaves the image";
        window_centre[i] = Eigen::Vector2i(cu, cv);
        const Eigen::Matrix2d J_plane = g0[i].J.inverse();  // mm per px about the ring
        double border_sum = 0.0, band_sum = 0.0;
        int border_n = 0, band_n = 0, clipped_n = 0, window_n = 0;
        for (int v = cv - half; v <= cv + half; ++v) {
            const std::uint8_t* row = image.row(v);
            for (int u = cu - half; u <= cu + half; ++u) {
                const double x = u - g0[i].centre.x(), y = v - g0[i].centre.y();
                const double r = std::hypot(x, y);
                if (r > window_radius) continue;
                const Eigen::Vector2d plane = target.points_mm[i].head<2>() + J_plane * Eigen::Vector2d(x, y);
                if (plane.x() < rect_lo.x() || plane.y() < rect_lo.y() || plane.x() > rect_hi.x() ||
                    plane.y() > rect_hi.y())
                    continue;
                pixels.x.push_back(static_cast<float>(u - cu));
                pixels.y.push_back(static_cast<float>(v - cv));
                pixels.value.push_back(row[u]);
                pixels.ring.push_back(static_cast<std::uint8_t>(i));
                ++window_n;
                clipped_n += row[u] >= kSaturatedGrey;
                if (r > window_radius - 1.5) {
                    border_sum += row[u];
                    ++border_n;
                } else if (r > 0.55 * r_major && r < 0.95 * r_major) {
                    band_sum += row[u];
                    ++band_n;
                }
            }
        }
        pixels.clipped[i] = double(clipped_n) / std::max(1, window_n);
        const double B = border_sum / std::max(1, border_n);
        theta[light_index(i)] = B;
        theta[light_index(i) + 1] = std::max(3.0, B - band_sum / std::max(1, band_n));
    }
    return nullptr;
}

// One print under one light: each ring dark enough, and its contrast D/B the same whatever
// the light's ramp (it scales B and D alike); a blob of clutter taken for a ring has its own.
// Returns a reason, or nullptr.
const char* light_disagreement(const JointVector& th, const RingWindowPixels& pixels, const TargetRingsLimits& limits) {
    // The contrasts' range over the rings, with or without those whose windows are clipped.
    const auto contrasts = [&](bool with_clipped, double& lo, double& hi) {
        lo = 1e9;
        hi = 0.0;
        int n = 0;
        for (int i = 0; i < kTargetPoints; ++i) {
            if (!with_clipped && pixels.clipped[i] > kMaxClippedForContrast) continue;
            const double contrast = th[light_index(i) + 1] / std::max(1.0, th[light_index(i)]);
            lo = std::min(lo, contrast);
            hi = std::max(hi, contrast);
            ++n;
        }
        return n;
    };
    for (int i = 0; i < kTargetPoints; ++i)
        if (th[light_index(i) + 1] < limits.min_darkness) return "target rings: a ring too faint";
    double lo = 0.0, hi = 0.0;
    contrasts(true, lo, hi);
    if (hi <= limits.max_contrast_ratio * lo) return nullptr;
    // A ring whose window is mostly at the top level may have its background free upwards, and
    // its D/B then says nothing: the others must agree, and its contrast, at least
    // 1 − (B − D)/255 with B ≥ 255, must be able to.
    if (contrasts(false, lo, hi) < 3 || hi > limits.max_contrast_ratio * lo)
        return "target rings: the rings' contrasts differ";
    for (int i = 0; i < kTargetPoints; ++i) {
        if (pixels.clipped[i] <= kMaxClippedForContrast) continue;
        const double dark = th[light_index(i)] - th[light_index(i) + 1];
        if (1.0 - dark / kSaturatedGrey > limits.max_contrast_ratio * lo)
            return "target rings: the rings' contrasts differ";
    }
    return nullptr;
}

// A pixel at the sensor's top level says only that the light there was at least that much: where
// the model is brighter, it fits (a light ramp saturates one end of the card; its ring is then
// measured against the background the rest of its window shows, and its contrast agrees).
inline bool censored(double model, float value) { return value >= kSaturatedGrey && model >= value; }

// The five ring models over the gathered pixels as one function of θ (the pose moving the
// guess, σ, each ring's light and centre offset), and Levenberg–Marquardt on it.
class JointRingsModel {
public:
    JointRingsModel(const CameraModel& camera, const TargetModel& target, const Transform& T_guess,
                    const std::array<Eigen::Vector2i, kTargetPoints>& window_centre, const RingWindowPixels& pixels,
                    double huber_c, double max_blur_px)
        : camera_(camera),
          target_(target),
          T_guess_(T_guess),
          window_centre_(window_centre),
          pixels_(pixels),
          huber_c_(huber_c),
          max_blur_px_(max_blur_px),
          n_(static_cast<int>(pixels.value.size())) {}

    int pixel_count() const { return n_; }
    Transform pose(const JointVector& th) const { return apply_pose_step(T_guess_, th.data()); }

    bool geometry(const JointVector& th, RingGeometries& g) const {
        const Transform T = pose(th);
        for (int i = 0; i < kTargetPoints; ++i)
            if (!ring_geometry(camera_, T, target_.points_mm[i], target_.ring_outer_radius_mm(), g[i])) return false;
        return true;
    }

    // The Huber cost at θ with the rings' inner/outer ratio kk (0: dark disks), each ring's share
    // in per_ring if given.
    double cost(const JointVector& th, double kk, PerRing* per_ring) const {
        RingGeometries g;
        if (!geometry(th, g)) return std::numeric_limits<double>::infinity();
        const std::array<Vector, kTargetPoints> t = ring_vectors(th, g, kk);
        double c = 0.0;
        if (per_ring) per_ring->fill(0.0);
        Pixel px;
        for (int n = 0; n < n_; ++n) {
            evaluate(t[pixels_.ring[n]], pixels_.x[n], pixels_.y[n], false, px);
            if (censored(px.model, pixels_.value[n])) continue;
            const double l = huber_loss(px.model - pixels_.value[n], huber_c_);
            c += l;
            if (per_ring) (*per_ring)[pixels_.ring[n]] += l;
        }
        return c;
    }

    // The sum of squared residuals of the inliers (within the Huber threshold), and their count.
    double inlier_sse(const JointVector& th, const RingGeometries& g, double kk, int& inliers) const {
        const std::array<Vector, kTargetPoints> t = ring_vectors(th, g, kk);
        double sse = 0.0;
        inliers = 0;
        Pixel px;
        for (int n = 0; n < n_; ++n) {
            evaluate(t[pixels_.ring[n]], pixels_.x[n], pixels_.y[n], false, px);
            if (censored(px.model, pixels_.value[n])) continue;
            const double r = px.model - pixels_.value[n];
            if (std::abs(r) <= huber_c_) {
                sse += r * r;
                ++inliers;
            }
        }
        return sse;
    }

    // Minimises the cost from θ; the pose and the offsets are held unless freed. Returns the cost.
    double minimise(JointVector& th, double kk, int max_iterations, bool pose_free, bool offsets_free,
                    int& iterations) {
        double cost_now = cost(th, kk, nullptr);
        double lambda = 1e-3;
        bool converged = false;
        for (iterations = 0; iterations < max_iterations && !converged; ++iterations) {
            RingGeometries g;
            if (!geometry(th, g)) break;
            JointMatrix H;
            JointVector grad;
            if (!linearise(th, g, kk, H, grad)) return cost_now;
            auto hold = [&](int m) {
                H.row(m).setZero();
                H.col(m).setZero();
                H(m, m) = 1.0;
                grad[m] = 0.0;
            };
            if (!pose_free)
                for (int m = 0; m < kPoseParams; ++m) hold(m);
            if (!offsets_free)
                for (int m = kOffsetBase; m < kJointParams; ++m) hold(m);
            last_H_ = H;
            if (!damped_step(th, g, kk, H, grad, cost_now, lambda, converged)) converged = true;
        }
        return cost_now;
    }

    // JᵀWJ at minimise()'s last linearisation (with the held parameters' rows made unit).
    const JointMatrix& last_normal_matrix() const { return last_H_; }

private:
    // Ring i's model vector (see Index) at θ, relative to its window centre.
    Vector ring_vector(const JointVector& th, const RingGeometry& g, int i, double kk) const {
        Vector t;
        t[kCx] = g.centre.x() + th[offset_index(i)] - window_centre_[i].x();
        t[kCy] = g.centre.y() + th[offset_index(i) + 1] - window_centre_[i].y();
        t[kQa] = g.Q(0, 0);
        t[kQb] = g.Q(0, 1);
        t[kQc] = g.Q(1, 1);
        t[kK] = kk;
        t[kSigma] = th[kSigmaIndex];
        for (int j = 0; j < kRingParams; ++j) t[kB + j] = th[light_index(i) + j];
        return t;
    }

    std::array<Vector, kTargetPoints> ring_vectors(const JointVector& th, const RingGeometries& g, double kk) const {
        std::array<Vector, kTargetPoints> t;
        for (int i = 0; i < kTargetPoints; ++i) t[i] = ring_vector(th, g[i], i, kk);
        return t;
    }

    // ∂(cx, cy, qa, qb, qc)/∂pose per ring, by central differences.
    bool pose_derivatives(const JointVector& th,
                          std::array<Eigen::Matrix<double, 5, kPoseParams>, kTargetPoints>& F) const {
        for (int m = 0; m < kPoseParams; ++m) {
            const double eps = m < 3 ? 1e-5 : 1e-3;
            JointVector a = th, b = th;
            a[m] += eps;
            b[m] -= eps;
            RingGeometries ga, gb;
            if (!geometry(a, ga) || !geometry(b, gb)) return false;
            for (int i = 0; i < kTargetPoints; ++i) {
                const Eigen::Vector2d dc = (ga[i].centre - gb[i].centre) / (2 * eps);
                const Eigen::Matrix2d dQ = (ga[i].Q - gb[i].Q) / (2 * eps);
                F[i].col(m) << dc.x(), dc.y(), dQ(0, 0), dQ(0, 1), dQ(1, 1);
            }
        }
        return true;
    }

    // The Gauss–Newton system JᵀWJ, JᵀWr at θ (IRLS weights of the Huber loss). Each pixel
    // touches only kPixelParams of θ.
    bool linearise(const JointVector& th, const RingGeometries& g, double kk, JointMatrix& H, JointVector& grad) const {
        std::array<Eigen::Matrix<double, 5, kPoseParams>, kTargetPoints> F;
        if (!pose_derivatives(th, F)) return false;
        const std::array<Vector, kTargetPoints> t = ring_vectors(th, g, kk);
        H.setZero();
        grad.setZero();
        Pixel px;
        std::array<int, kPixelParams> idx{};
        std::array<double, kPixelParams> J{};
        for (int n = 0; n < n_; ++n) {
            const int i = pixels_.ring[n];
            const Vector& ti = t[i];
            evaluate(ti, pixels_.x[n], pixels_.y[n], true, px);
            if (censored(px.model, pixels_.value[n])) continue;
            const double r = px.model - pixels_.value[n];
            const double w = huber_weight(r, huber_c_);
            double dgeom[5];
            for (int j = 0; j < 5; ++j) dgeom[j] = -ti[kD] * px.dP[j];
            dgeom[0] -= ti[kGx];
            dgeom[1] -= ti[kGy];
            for (int m = 0; m < kPoseParams; ++m) {
                double s = 0.0;
                for (int j = 0; j < 5; ++j) s += dgeom[j] * F[i](j, m);
                idx[m] = m;
                J[m] = s;
            }
            idx[6] = kSigmaIndex;
            J[6] = -ti[kD] * px.dP[6];
            const int base = light_index(i);
            idx[7] = base;
            J[7] = 1.0;
            idx[8] = base + 1;
            J[8] = -px.P;
            idx[9] = base + 2;
            J[9] = pixels_.x[n] - ti[kCx];
            idx[10] = base + 3;
            J[10] = pixels_.y[n] - ti[kCy];
            idx[11] = offset_index(i);
            J[11] = dgeom[0];
            idx[12] = offset_index(i) + 1;
            J[12] = dgeom[1];
            for (int a = 0; a < kPixelParams; ++a) {
                const double wa = w * J[a];
                grad[idx[a]] += wa * r;
                for (int b = 0; b < kPixelParams; ++b) H(idx[a], idx[b]) += wa * J[b];
            }
        }
        return true;
    }

    // One accepted Levenberg–Marquardt step from θ, raising λ until the cost falls within the
    // trust region; false when none is found.
    bool damped_step(JointVector& th, const RingGeometries& g, double kk, const JointMatrix& H, const JointVector& grad,
                     double& cost_now, double& lambda, bool& converged) const {
        while (lambda < 1e8) {
            JointMatrix A = H;
            A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
            const JointVector step = A.ldlt().solve(-grad);
            if (!step.allFinite()) {
                lambda *= 10.0;
                continue;
            }
            JointVector next = th + step;
            next[kSigmaIndex] = std::clamp(next[kSigmaIndex], 0.3, max_blur_px_ + 1.0);
            for (int i = 0; i < kTargetPoints; ++i) {
                double& D = next[light_index(i) + 1];
                D = std::clamp(D, 0.5, 255.0);
            }
            RingGeometries gn;
            if (!geometry(next, gn)) {
                lambda *= 4.0;
                continue;
            }
            // A trust region: no centre moves more than a pixel, no size more than a quarter.
            double move = 0.0, size_change = 0.0;
            for (int i = 0; i < kTargetPoints; ++i) {
                const Eigen::Vector2d offset_step(step[offset_index(i)], step[offset_index(i) + 1]);
                move = std::max(move, (gn[i].centre - g[i].centre + offset_step).norm());
                size_change = std::max(size_change, std::abs(gn[i].Q.trace() / g[i].Q.trace() - 1.0));
            }
            if (move > 1.0 || size_change > 0.5 || std::abs(step[kSigmaIndex]) > 0.5 * th[kSigmaIndex] + 0.2) {
                lambda *= 4.0;
                continue;
            }
            const double next_cost = cost(next, kk, nullptr);
            if (next_cost < cost_now) {
                converged = cost_now - next_cost < 1e-4 * cost_now || move < 1e-3;
                th = next;
                cost_now = next_cost;
                lambda = std::max(1e-7, lambda / 3.0);
                return true;
            }
            lambda *= 4.0;
        }
        return false;
    }

    const CameraModel& camera_;
    const TargetModel& target_;
    const Transform& T_guess_;
    const std::array<Eigen::Vector2i, kTargetPoints>& window_centre_;
    const RingWindowPixels& pixels_;
    double huber_c_, max_blur_px_;
    int n_;
    JointMatrix last_H_ = JointMatrix::Identity();
};

// Copies the fitted pose's rings into `out` (centres, ellipses, light, the largest move from
// the guess).
void report_rings(const JointVector& theta, const RingGeometries& g, const RingGeometries& g0, TargetRingsFit& out) {
    for (int i = 0; i < kTargetPoints; ++i) {
        out.centre_px[i] = g[i].centre;
        out.centre_shift_px = std::max(out.centre_shift_px, (g[i].centre - g0[i].centre).norm());
        out.outer[i] = outer_ellipse(g[i]);
        out.background[i] = theta[light_index(i)];
        out.darkness[i] = theta[light_index(i) + 1];
    }
}

// The CCC's signature is its holes: the same five fitted again as dark disks, from the fitted
// pose. Fills hole_snr (each ring's share) and hole_snr_total; returns a reason, or nullptr.
const char* weigh_holes(JointRingsModel& model, const JointVector& theta, double cost, const PerRing& ring_cost,
                        double noise, const TargetRingsLimits& limits, TargetRingsFit& out) {
    JointVector disk = theta;
    int disk_iterations = 0;
    const double dcost =
        model.minimise(disk, 0.0, kMaxJointIterations / 2, /*pose_free=*/true, /*offsets_free=*/false, disk_iterations);
    PerRing disk_cost{};
    model.cost(disk, 0.0, &disk_cost);
    out.hole_snr_total = std::sqrt(std::max(0.0, dcost - cost)) / noise;
    double weakest = 1e9;
    for (int i = 0; i < kTargetPoints; ++i) {
        const double d = disk_cost[i] - ring_cost[i];
        out.hole_snr[i] = (d > 0.0 ? 1.0 : -1.0) * std::sqrt(std::abs(d)) / noise;
        weakest = std::min(weakest, out.hole_snr[i]);
    }
    if (out.hole_snr_total < limits.min_hole_snr_total) return "target rings: their holes are not seen";
    if (weakest < limits.min_ring_hole_snr) return "target rings: a ring's hole is not seen";
    return nullptr;
}

// Each ring where it lies by itself: its centre let go of the pose (pose held, light free)
// must stay where the pose puts it. A ring near, but not at, the layout's place (a stray CCC
// beside an incomplete target) passes the joint fit and fails here. Also sets the pose's own
// orientation uncertainty. Returns a reason, or nullptr.
const char* check_ring_offsets(JointRingsModel& model, const JointVector& theta, double kk, double s2,
                               const TargetRingsLimits& limits, TargetRingsFit& out) {
    JointVector free = theta;
    int free_iterations = 0;
    model.minimise(free, kk, kRingOffsetIterations, /*pose_free=*/false, /*offsets_free=*/true, free_iterations);
    const JointMatrix cov = model.last_normal_matrix().ldlt().solve(JointMatrix::Identity()) * s2;
    {
        // The pose's uncertainty, from one joint (pose-free) linearisation at the fit.
        int it = 0;
        JointVector again = theta;
        model.minimise(again, kk, 1, /*pose_free=*/true, /*offsets_free=*/false, it);
        const JointMatrix pose_cov = model.last_normal_matrix().ldlt().solve(JointMatrix::Identity()) * s2;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> re(pose_cov.block<3, 3>(0, 0));
        out.rotation_sigma_deg = std::sqrt(std::max(0.0, re.eigenvalues()(2))) * 180.0 / std::numbers::pi;
    }
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector2d offset(free[offset_index(i)], free[offset_index(i) + 1]);
        const Eigen::Matrix2d c = cov.block<2, 2>(offset_index(i), offset_index(i));
        out.ring_offset_px[i] = offset.norm();
        const double chi2 = c.allFinite() && c.determinant() > 0.0 ? offset.dot(c.ldlt().solve(offset)) : 1e9;
        out.ring_offset_chi2[i] = chi2;
        if (offset.norm() > limits.max_ring_offset_px || chi2 > limits.max_ring_offset_chi2)
            return "target rings: a ring lies off the pose's place";
    }
    return nullptr;
}

}  // namespace

TargetRingsFitter::TargetRingsFitter(const CameraModel& camera, const TargetModel& target)
    : camera_(camera), target_(target) {
    constexpr std::size_t kMaxPixels = kTargetPoints * 41 * 41;
    pixels_.x.reserve(kMaxPixels);
    pixels_.y.reserve(kMaxPixels);
    pixels_.value.reserve(kMaxPixels);
    pixels_.ring.reserve(kMaxPixels);
    (void)blurred_disk();
}

bool TargetRingsFitter::fit(ImageView image, const Transform& T_guess, double noise_sigma,
                            const TargetRingsLimits& limits, TargetRingsFit& out) {
    out = TargetRingsFit{};
    reason_ = "";
    auto refuse = [&](const char* reason) {
        reason_ = reason;
        return false;
    };
    const double k = target_.ring_inner_over_outer();
    RingGeometries g0;
    for (int i = 0; i < kTargetPoints; ++i)
        if (!ring_geometry(camera_, T_guess, target_.points_mm[i], target_.ring_outer_radius_mm(), g0[i]))
            return refuse("target rings: a ring is not imaged by the guess pose");
    JointVector theta = JointVector::Zero();
    theta[kSigmaIndex] = 1.2;
    std::array<Eigen::Vector2i, kTargetPoints> window_centre;
    if (const char* why = gather_ring_windows(image, target_, g0, pixels_, window_centre, theta)) return refuse(why);
    const double noise = std::max(1.0, noise_sigma);
    JointRingsModel model(camera_, target_, T_guess, window_centre, pixels_, 2.5 * noise, limits.max_blur_px);

    // The light first, at the guess's geometry (most layouts of clutter end here, cheaply);
    // then the pose with it.
    int iterations = 0, light_iterations = 0;
    model.minimise(theta, k, kLightIterations, /*pose_free=*/false, /*offsets_free=*/false, light_iterations);
    if (const char* why = light_disagreement(theta, pixels_, limits)) return refuse(why);
    model.minimise(theta, k, kMaxJointIterations, /*pose_free=*/true, /*offsets_free=*/false, iterations);
    out.iterations = iterations;
    PerRing ring_cost{};
    const double cost = model.cost(theta, k, &ring_cost);
    out.cost = cost;
    if (!std::isfinite(cost) || !theta.allFinite()) return refuse("target rings: the fit diverged");
    RingGeometries g;
    model.geometry(theta, g);
    out.T_camera_target = model.pose(theta);
    out.blur_sigma_px = theta[kSigmaIndex];
    int inliers = 0;
    const double sse = model.inlier_sse(theta, g, k, inliers);
    out.rms_residual = std::sqrt(sse / std::max(1, inliers));
    report_rings(theta, g, g0, out);

    if (out.centre_shift_px > limits.max_centre_shift_px)
        return refuse("target rings: the fit moved far from the guess");
    if (out.rms_residual > limits.max_residual_over_noise * noise)
        return refuse("target rings: the model does not fit the pixels");
    if (out.blur_sigma_px > limits.max_blur_px) return refuse("target rings: blurred past their holes");
    if (const char* why = light_disagreement(theta, pixels_, limits)) return refuse(why);
    if (const char* why = weigh_holes(model, theta, cost, ring_cost, noise, limits, out)) return refuse(why);
    const double dof = std::max(1, model.pixel_count() - kJointParams);
    const double s2 = std::max(noise * noise, sse / dof);
    if (const char* why = check_ring_offsets(model, theta, k, s2, limits, out)) return refuse(why);
    return true;
}

}  // namespace teleaid
