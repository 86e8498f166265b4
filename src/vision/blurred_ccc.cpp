#include "teleaid/vision/blurred_ccc.hpp"

#include <algorithm>
#include <cmath>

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
    Eigen::Matrix2d Q;      // grown by the margin
    Eigen::Vector2d u = Eigen::Vector2d::UnitX();
    double half_length = 0.0;
    double qu_inv = 0.0;  // 1 / (uᵀ Q u)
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

}  // namespace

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
    const int max_pixels = static_cast<int>(mask_x_.size());
    Eigen::Vector2d c = guess.centre_px;
    Eigen::Vector2d streak = guess.streak_px;
    const double k2 = guess.inner_over_outer * guess.inner_over_outer;
    // Filled-outer-ellipse covariance (a uniform ellipse: semi-axes² / 4).
    const Eigen::Matrix2d outer_cov = 0.25 * guess.outer_form.inverse();
    const double ring_area = 3.14159265358979323846 / std::sqrt(guess.outer_form.determinant()) * (1.0 - k2);

    // Collects the mask's pixels about c; returns their count, 0 if it leaves the image or is too large.
    auto collect = [&](const Footprint& fp, const Eigen::Vector2d& centre) {
        const int x0 = static_cast<int>(std::floor(centre.x() - fp.half_extent.x()));
        const int x1 = static_cast<int>(std::ceil(centre.x() + fp.half_extent.x()));
        const int y0 = static_cast<int>(std::floor(centre.y() - fp.half_extent.y()));
        const int y1 = static_cast<int>(std::ceil(centre.y() + fp.half_extent.y()));
        if (x0 < 1 || y0 < 1 || x1 >= image.width - 2 || y1 >= image.height - 2) return -1;
        int n = 0;
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x)
                if (fp.inside(Eigen::Vector2d(x - centre.x(), y - centre.y()))) {
                    if (n >= max_pixels) return 0;
                    mask_x_[static_cast<std::size_t>(n)] = x;
                    mask_y_[static_cast<std::size_t>(n)] = y;
                    ++n;
                }
        return n;
    };
    // The background: the card's white around the ring, the 80th percentile of a one-pixel
    // frame just outside the footprint's box (the frame may cross the card's edge, clutter).
    auto background_of = [&](const Footprint& fp, const Eigen::Vector2d& centre) {
        const int x0 = std::max(0, static_cast<int>(std::floor(centre.x() - fp.half_extent.x())) - 2);
        const int x1 = std::min(image.width - 1, static_cast<int>(std::ceil(centre.x() + fp.half_extent.x())) + 2);
        const int y0 = std::max(0, static_cast<int>(std::floor(centre.y() - fp.half_extent.y())) - 2);
        const int y1 = std::min(image.height - 1, static_cast<int>(std::ceil(centre.y() + fp.half_extent.y())) + 2);
        float* v = values_.data();
        int n = 0;
        const int cap = static_cast<int>(values_.size());
        for (int x = x0; x <= x1 && n + 2 < cap; ++x) {
            v[n++] = image.row(y0)[x];
            v[n++] = image.row(y1)[x];
        }
        for (int y = y0 + 1; y < y1 && n + 2 < cap; ++y) {
            v[n++] = image.row(y)[x0];
            v[n++] = image.row(y)[x1];
        }
        if (n == 0) return 0.0;
        std::nth_element(v, v + (4 * n) / 5, v + n);
        return static_cast<double>(v[(4 * n) / 5]);
    };

    // 0. Where the prediction is loose: a box matched filter over the uncertainty (the mean
    // grey level around the footprint's box minus that inside it, darker inside is better).
    if (guess.uncertainty_px > 1.5) {
        const Footprint tight(guess.outer_form, streak, 0.0);
        const int hx = std::max(1, static_cast<int>(0.8 * tight.half_extent.x()));
        const int hy = std::max(1, static_cast<int>(0.8 * tight.half_extent.y()));
        const int gx = hx + std::max(2, hx / 2), gy = hy + std::max(2, hy / 2);  // the surround box
        const int U = static_cast<int>(std::ceil(guess.uncertainty_px));
        const int cx = static_cast<int>(std::lround(c.x())), cy = static_cast<int>(std::lround(c.y()));
        const int x0 = cx - U - gx, y0 = cy - U - gy, x1 = cx + U + gx, y1 = cy + U + gy;
        if (x0 < 0 || y0 < 0 || x1 >= image.width || y1 >= image.height)
            return reason_ = "ring window leaves the image", false;
        const int w = x1 - x0 + 2, h = y1 - y0 + 2;
        if (static_cast<std::size_t>(w) * h > integral_.size()) return reason_ = "ring window too large", false;
        for (int x = 0; x < w; ++x) integral_[static_cast<std::size_t>(x)] = 0;
        for (int y = 1; y < h; ++y) {
            const std::uint8_t* row = image.row(y0 + y - 1) + x0;
            std::uint32_t run = 0;
            std::uint32_t* dst = integral_.data() + static_cast<std::size_t>(y) * w;
            dst[0] = 0;
            for (int x = 1; x < w; ++x) {
                run += row[x - 1];
                dst[x] = dst[x - w] + run;
            }
        }
        auto box = [&](int ax, int ay, int bx, int by) {  // inclusive, window coordinates
            const std::uint32_t* I = integral_.data();
            return double(I[(by + 1) * w + bx + 1]) - double(I[ay * w + bx + 1]) - double(I[(by + 1) * w + ax]) + double(I[ay * w + ax]);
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
    }

    // 1. Darkness centroid, re-centring the mask.
    double background = 0.0;
    int n = 0;
    for (int it = 0; it < 4; ++it) {
        const double margin = 2.0 + 0.1 * streak.norm() + (it == 0 ? 1.5 : 0.0);
        const Footprint fp(guess.outer_form, streak, margin);
        n = collect(fp, c);
        if (n <= 0) return reason_ = n < 0 ? "ring window leaves the image" : "ring window too large", false;
        background = background_of(fp, c);
        // Darkness above a floor of a fifth of the deepest: the background's error and the
        // noise over the mask's many pixels then cannot inflate the moments. The weights stay
        // point-symmetric for a point-symmetric ring, so the centroid is still its centre.
        float darkest = 0.0f;
        for (int i = 0; i < n; ++i)
            darkest = std::max(darkest, static_cast<float>(background - image.row(mask_y_[static_cast<std::size_t>(i)])[mask_x_[static_cast<std::size_t>(i)]]));
        const double floor = 0.2 * darkest;
        double mass = 0.0;
        Eigen::Vector2d first = Eigen::Vector2d::Zero();
        Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
        for (int i = 0; i < n; ++i) {
            const double d = std::max(0.0, background - image.row(mask_y_[static_cast<std::size_t>(i)])[mask_x_[static_cast<std::size_t>(i)]] - floor);
            const Eigen::Vector2d q(mask_x_[static_cast<std::size_t>(i)] - c.x(), mask_y_[static_cast<std::size_t>(i)] - c.y());
            mass += d;
            first += d * q;
            second += d * q * q.transpose();
        }
        if (!(mass > 0.0)) return reason_ = "no darkness in the ring window", false;
        const Eigen::Vector2d shift = first / mass;
        const Eigen::Matrix2d M = second / mass - shift * shift.transpose();
        c += shift;
        // The streak: the moments' excess over the sharp ring's along one direction (defocus
        // adds the same to every direction, so only the eigenvalue difference counts).
        const Eigen::Matrix2d excess = M - (1.0 + k2) * outer_cov;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(excess);
        const double l2 = 12.0 * std::max(0.0, es.eigenvalues()(1) - es.eigenvalues()(0));
        Eigen::Vector2d s = std::sqrt(l2) * es.eigenvectors().col(1);
        if (s.dot(guess.streak_px) < 0.0) s = -s;
        {
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> em(M);
            out.radius_px = 2.0 * std::sqrt(std::max(0.0, em.eigenvalues()(0)) / (1.0 + k2));
        }
        // The mask follows the measured streak only where none was expected (ACQUIRE of a
        // component whose shape gave none); a prediction is steadier than moments of a window
        // that may hold a card edge.
        if (it >= 1 && guess.streak_px.norm() < 1.0) streak = s;
        out.streak_px = s;
        if (it >= 2 && shift.norm() < 0.05) break;
    }

    // 2. Point symmetry: Gauss–Newton on r(p) = I(p) − I(2c − p). Huber weights while far,
    // then Tukey's biweight, which gives pairs with a card edge or clutter smeared into one
    // side no weight at all (a ring with an off-centre hole is asymmetric all round its hole
    // instead, which raises the inliers' residual).
    const Footprint fp(guess.outer_form, streak, 1.5 + 0.1 * streak.norm());
    n = collect(fp, c);
    if (n <= 0) return reason_ = n < 0 ? "ring window leaves the image" : "ring window too large", false;
    double sigma_r = 1.5, rms = 0.0, outliers = 0.0;
    Eigen::Vector2d mask_centre = c;
    float* res = values_.data();
    float* gus = res + n;
    float* gvs = gus + n;
    int it = 0, used = 0;
    constexpr int kHuberIterations = 3, kMaxIterations = 12;
    for (; it < kMaxIterations; ++it) {
        if ((c - mask_centre).norm() > 0.5) {
            n = collect(fp, c);
            if (n <= 0) return reason_ = "ring window leaves the image", false;
            mask_centre = c;
            gus = res + n;
            gvs = gus + n;
        }
        used = 0;
        for (int i = 0; i < n; ++i) {
            const int x = mask_x_[static_cast<std::size_t>(i)], y = mask_y_[static_cast<std::size_t>(i)];
            float v, gu, gv;
            if (!sample_grad(image, 2.0 * c.x() - x, 2.0 * c.y() - y, v, gu, gv)) {
                res[i] = NAN;
                continue;
            }
            res[i] = static_cast<float>(image.row(y)[x]) - v;
            gus[i] = gu;
            gvs[i] = gv;
            ++used;
        }
        if (used < n / 2) return reason_ = "ring window leaves the image", false;
        if (it == 0 || it == kHuberIterations) {
            float* tmp = gvs + n;
            int m = 0;
            for (int i = 0; i < n; ++i)
                if (!std::isnan(res[i])) tmp[m++] = std::abs(res[i]);
            sigma_r = std::max(1.5, 1.4826 * median_of(tmp, m));
        }
        const bool tukey = it >= kHuberIterations;
        const double huber = 2.5 * sigma_r, tukey_c = 4.685 * sigma_r;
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
        rms = std::sqrt(sum_wr2 / std::max(1.0, sum_w));
        outliers = double(out_count) / std::max(1, used);
        if (std::abs(A.determinant()) < 1e-9) return reason_ = "ring window has no edges", false;
        const Eigen::Vector2d delta = -A.inverse() * b;
        const double step = delta.norm();
        c += step > 2.0 ? Eigen::Vector2d(delta * (2.0 / step)) : delta;
        if (tukey && step < 0.005) break;
    }
    if (!c.allFinite() || (c - guess.centre_px).norm() > guess.uncertainty_px + 0.5 * guess.streak_px.norm() + 3.0)
        return reason_ = "symmetry centre far from the prediction", false;
    // The streak from the moments of the symmetric pairs' darkness (the inliers).
    {
        const double tukey_c = 4.685 * sigma_r;
        float darkest = 0.0f;
        for (int i = 0; i < n; ++i)
            darkest = std::max(darkest, static_cast<float>(background - image.row(mask_y_[static_cast<std::size_t>(i)])[mask_x_[static_cast<std::size_t>(i)]]));
        double mass = 0.0;
        Eigen::Vector2d first = Eigen::Vector2d::Zero();
        Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
        for (int i = 0; i < n; ++i) {
            if (std::isnan(res[i]) || std::abs(res[i]) >= tukey_c) continue;
            const double d = std::max(0.0, background - image.row(mask_y_[static_cast<std::size_t>(i)])[mask_x_[static_cast<std::size_t>(i)]] - 0.2 * darkest);
            const Eigen::Vector2d q(mask_x_[static_cast<std::size_t>(i)] - c.x(), mask_y_[static_cast<std::size_t>(i)] - c.y());
            mass += d;
            first += d * q;
            second += d * q * q.transpose();
        }
        if (mass > 0.0) {
            const Eigen::Vector2d m1 = first / mass;
            const Eigen::Matrix2d M = second / mass - m1 * m1.transpose();
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> em(M);
            out.radius_px = 2.0 * std::sqrt(std::max(0.0, em.eigenvalues()(0)) / (1.0 + k2));
            const Eigen::Matrix2d excess = M - (1.0 + k2) * outer_cov;
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(excess);
            Eigen::Vector2d s2 = std::sqrt(12.0 * std::max(0.0, es.eigenvalues()(1) - es.eigenvalues()(0))) * es.eigenvectors().col(1);
            if (s2.dot(guess.streak_px) < 0.0) s2 = -s2;
            out.streak_px = s2;
        }
    }
    out.outlier_fraction = outliers;
    // The symmetry judged without robust weights over the ring's own footprint (half a pixel
    // beyond its smeared outer edge): an off-centre hole is asymmetric there and cannot hide
    // among down-weighted pairs; a card edge smeared in from outside mostly stays outside it.
    double tight_rms = 0.0;
    {
        const Footprint tight(guess.outer_form, streak, 0.5);
        double sum = 0.0;
        int m = 0;
        for (int i = 0; i < n; ++i) {
            if (std::isnan(res[i])) continue;
            const Eigen::Vector2d q(mask_x_[static_cast<std::size_t>(i)] - c.x(), mask_y_[static_cast<std::size_t>(i)] - c.y());
            if (!tight.inside(q)) continue;
            sum += double(res[i]) * res[i];
            ++m;
        }
        tight_rms = m > 0 ? std::sqrt(sum / m) : INFINITY;
    }

    // 3. The checks.
    float* d = values_.data();
    double mass = 0.0;
    for (int i = 0; i < n; ++i) {
        d[i] = static_cast<float>(background - image.row(mask_y_[static_cast<std::size_t>(i)])[mask_x_[static_cast<std::size_t>(i)]]);
        mass += d[i];
    }
    std::nth_element(d, d + (9 * n) / 10, d + n);
    const double depth = d[(9 * n) / 10];
    out.centre_px = c;
    out.background = background;
    out.darkness = depth;
    out.asymmetry = depth > 0.0 ? std::max(rms, tight_rms) / depth : INFINITY;
    out.mass_ratio = depth > 0.0 ? mass / (depth * ring_area) : 0.0;
    out.iterations = it;
    out.pixels = n;
    // Across the streak: the ring's band against its centre (a dot is darkest at its centre).
    Eigen::Vector2d across = out.streak_px.norm() > 1.0 ? Eigen::Vector2d(-out.streak_px.y(), out.streak_px.x()).normalized()
                                                        : Eigen::Vector2d::UnitX();
    double band = 0.0, centre_dark = 0.0;
    for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d dir = k == 0 ? across : Eigen::Vector2d(-across.y(), across.x());
        if (k == 1 && out.streak_px.norm() > 1.0) break;  // along a streak the band is smeared over the hole
        const double rho = 1.0 / std::sqrt(dir.dot(guess.outer_form * dir));
        const double at = 0.5 * (1.0 + guess.inner_over_outer) * rho;
        for (int s = -1; s <= 1; s += 2)
            band += background - sample(image, c.x() + s * at * dir.x(), c.y() + s * at * dir.y());
        centre_dark += 2.0 * (background - sample(image, c.x(), c.y()));
    }
    out.hole_ratio = band > 0.0 ? centre_dark / band : INFINITY;
    if (out.streak_px.norm() <= 2.0) {
        // Not smeared: the means over the hole's core and the band's middle, less noisy than
        // single samples (small, faint rings).
        double core = background - sample(image, c.x(), c.y()), ring_band = 0.0;
        int n_core = 1, n_band = 0;
        const double core_limit = 0.7 * guess.inner_over_outer, band_lo = 0.5 * (1.0 + guess.inner_over_outer) - 0.15;
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d q(mask_x_[static_cast<std::size_t>(i)] - c.x(), mask_y_[static_cast<std::size_t>(i)] - c.y());
            const double rho = std::sqrt(q.dot(guess.outer_form * q));
            const double v = background - image.row(mask_y_[static_cast<std::size_t>(i)])[mask_x_[static_cast<std::size_t>(i)]];
            if (rho < core_limit) {
                core += v;
                ++n_core;
            } else if (rho >= band_lo && rho <= band_lo + 0.3) {
                ring_band += v;
                ++n_band;
            }
        }
        if (n_band > 0 && ring_band > 0.0) out.hole_ratio = (core / n_core) / (ring_band / n_band);
    }
    if (!(depth >= limits.min_darkness)) return reason_ = "ring too faint", false;
    if (!(out.asymmetry <= limits.max_asymmetry)) return reason_ = "ring window not point-symmetric", false;
    if (!(out.outlier_fraction <= limits.max_outlier_fraction)) return reason_ = "ring window not point-symmetric", false;
    if (!(out.hole_ratio <= limits.max_hole_ratio)) return reason_ = "no hole (a dot, not a ring)", false;
    if (!(out.mass_ratio >= limits.min_mass_ratio && out.mass_ratio <= limits.max_mass_ratio + 0.1 * out.streak_px.norm()))
        return reason_ = "ring darkness does not match its size", false;
    return true;
}

}  // namespace teleaid
