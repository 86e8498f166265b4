#include "teleaid/vision/ellipse_fit.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace teleaid {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The eigenvalues of a real 3×3 matrix as the roots of its characteristic cubic, in closed form
// (Eigen's general solver — Hessenberg, real Schur — costs ten times more, and both conic
// problems here are small, well-scaled matrices). Returns the number of real roots: 3 in
// `real`, or 1 in real[0] (the others are a complex pair).
int characteristic_roots(const Eigen::Matrix3d& M, double real[3]) {
    // λ³ − a λ² + b λ − c = 0
    const double a = M.trace();
    const double b = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0) + M(0, 0) * M(2, 2) - M(0, 2) * M(2, 0) + M(1, 1) * M(2, 2) -
                     M(1, 2) * M(2, 1);
    const double c = M.determinant();
    // λ = t + a/3: t³ + p t + q = 0
    const double p = b - a * a / 3.0;
    const double q = -2.0 * a * a * a / 27.0 + a * b / 3.0 - c;
    const double shift = a / 3.0;
    const double disc = q * q / 4.0 + p * p * p / 27.0;
    const auto polish = [&](double l) {  // one Newton step on the cubic itself
        const double f = ((l - a) * l + b) * l - c, df = (3.0 * l - 2.0 * a) * l + b;
        return df != 0.0 ? l - f / df : l;
    };
    if (disc > 0.0) {
        const double s = std::sqrt(disc);
        const double t = std::cbrt(-q / 2.0 + s) + std::cbrt(-q / 2.0 - s);
        real[0] = polish(t + shift);
        return 1;
    }
    const double m = 2.0 * std::sqrt(std::max(0.0, -p / 3.0));
    const double arg = m > 0.0 ? std::clamp(3.0 * q / (p * m), -1.0, 1.0) : 0.0;
    const double theta = std::acos(arg) / 3.0;
    for (int k = 0; k < 3; ++k) real[k] = polish(m * std::cos(theta - 2.0 * kPi * k / 3.0) + shift);
    return 3;
}

// The eigenvector of a simple eigenvalue λ: the null vector of M − λI, the largest cross
// product of two of its rows.
Eigen::Vector3d eigenvector_of(const Eigen::Matrix3d& M, double lambda) {
    const Eigen::Matrix3d A = M - lambda * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d c01 = A.row(0).transpose().cross(A.row(1).transpose());
    const Eigen::Vector3d c02 = A.row(0).transpose().cross(A.row(2).transpose());
    const Eigen::Vector3d c12 = A.row(1).transpose().cross(A.row(2).transpose());
    const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
    return n01 >= n02 && n01 >= n12 ? c01 : n02 >= n12 ? c02 : c12;
}

// False when M is singular to working precision relative to its largest entry (for the
// fitter's well-scaled scatter matrices).
bool inverse_3x3(const Eigen::Matrix3d& M, Eigen::Matrix3d& inv) {
    const double det = M.determinant();
    const double scale = M.cwiseAbs().maxCoeff();
    if (!std::isfinite(det) || !(std::abs(det) > 1e-13 * scale * scale * scale)) return false;
    inv(0, 0) = M(1, 1) * M(2, 2) - M(1, 2) * M(2, 1);
    inv(0, 1) = M(0, 2) * M(2, 1) - M(0, 1) * M(2, 2);
    inv(0, 2) = M(0, 1) * M(1, 2) - M(0, 2) * M(1, 1);
    inv(1, 0) = M(1, 2) * M(2, 0) - M(1, 0) * M(2, 2);
    inv(1, 1) = M(0, 0) * M(2, 2) - M(0, 2) * M(2, 0);
    inv(1, 2) = M(0, 2) * M(1, 0) - M(0, 0) * M(1, 2);
    inv(2, 0) = M(1, 0) * M(2, 1) - M(1, 1) * M(2, 0);
    inv(2, 1) = M(0, 1) * M(2, 0) - M(0, 0) * M(2, 1);
    inv(2, 2) = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    inv /= det;
    return inv.allFinite();
}

}  // namespace

void EllipseFitter::accumulate(const Eigen::Vector2d& p, double weight) {
    const Eigen::Vector2d q = to_local(p);
    const Eigen::Vector3d d1(q.x() * q.x(), q.x() * q.y(), q.y() * q.y());
    const Eigen::Vector3d d2(q.x(), q.y(), 1.0);
    const Eigen::Vector3d w1 = weight * d1;
    s1_.noalias() += w1 * d1.transpose();
    s2_.noalias() += w1 * d2.transpose();
    s3_.noalias() += (weight * d2) * d2.transpose();
    n_ += weight > 0.0 ? 1 : -1;
}

bool EllipseFitter::fit(Conic& local_conic) const {
    if (n_ < 6) return false;
    Eigen::Matrix3d s3_inv;
    if (!inverse_3x3(s3_, s3_inv)) return false;
    const Eigen::Matrix3d T = -s3_inv * s2_.transpose();
    const Eigen::Matrix3d M = s1_ + s2_ * T;
    // Premultiply by C1⁻¹ of the constraint 4ac − b² = 1.
    Eigen::Matrix3d Mc;
    Mc.row(0) = M.row(2) / 2.0;
    Mc.row(1) = -M.row(1);
    Mc.row(2) = M.row(0) / 2.0;
    // The ellipse is the eigenvector with 4ac − b² > 0 (Fitzgibbon et al.; one eigenvalue).
    double roots[3];
    const int real_roots = characteristic_roots(Mc, roots);
    int best = -1;
    double best_cond = 0.0;
    Eigen::Vector3d a1;
    for (int i = 0; i < real_roots; ++i) {
        Eigen::Vector3d v = eigenvector_of(Mc, roots[i]);
        const double norm = v.norm();
        if (!(norm > 0.0)) continue;
        v /= norm;
        const double cond = 4.0 * v(0) * v(2) - v(1) * v(1);
        if (cond > best_cond) {
            best_cond = cond;
            best = i;
            a1 = v;
        }
    }
    if (best < 0) return false;
    const Eigen::Vector3d a2 = T * a1;
    // a x² + b xy + c y² + d x + e y + f
    Eigen::Matrix3d& C = local_conic.C;
    C << a1(0), a1(1) / 2.0, a2(0) / 2.0, a1(1) / 2.0, a1(2), a2(1) / 2.0, a2(0) / 2.0, a2(1) / 2.0, a2(2);
    return std::isfinite(C.sum());
}

bool ellipse_params(const Conic& conic, EllipseParams& out) {
    const Eigen::Matrix3d& C = conic.C;
    const Eigen::Matrix2d A = C.topLeftCorner<2, 2>();
    const double det = A.determinant();
    if (!(det > 0.0) && !(det < 0.0)) return false;
    const Eigen::Vector2d centre = -A.inverse() * C.topRightCorner<2, 1>();
    const double f0 = C(2, 2) + C.topRightCorner<2, 1>().dot(centre);  // value at the centre
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(A);
    const Eigen::Vector2d& l = es.eigenvalues();
    // Ellipse: both eigenvalues of the sign opposite to f0.
    if (!(l(0) * f0 < 0.0 && l(1) * f0 < 0.0)) return false;
    const double r0 = std::sqrt(-f0 / l(0)), r1 = std::sqrt(-f0 / l(1));
    out.centre = centre;
    // Eigen sorts ascending: the smaller |λ| is the longer axis (when f0 < 0 and λ > 0).
    const int major = r0 >= r1 ? 0 : 1;
    out.semi_major = std::max(r0, r1);
    out.semi_minor = std::min(r0, r1);
    const Eigen::Vector2d axis = es.eigenvectors().col(major);
    out.angle = std::atan2(axis.y(), axis.x());
    return true;
}

bool concentric_centre(const Conic& inner, const Conic& outer, ConcentricCentre& out) {
    // Full pivoting: conics in pixel units are badly scaled (x² terms ~1, the constant ~r²).
    Eigen::FullPivLU<Eigen::Matrix3d> lu(inner.C);
    if (!lu.isInvertible()) return false;
    const Eigen::Matrix3d M = lu.inverse() * outer.C;
    double roots[3];
    const int real_roots = characteristic_roots(M, roots);
    // The eigenvalue that stands apart (the pair belongs to the line at infinity's side of the
    // pencil): the one farthest from its nearest neighbour, or the real one beside a complex pair.
    double apart = roots[0];
    if (real_roots == 3) {
        double best = -1.0;
        for (int i = 0; i < 3; ++i) {
            const double nearest =
                std::min(std::abs(roots[i] - roots[(i + 1) % 3]), std::abs(roots[i] - roots[(i + 2) % 3]));
            if (nearest > best) {
                best = nearest;
                apart = roots[i];
            }
        }
    }
    Eigen::Vector3d v = eigenvector_of(M, apart);
    const double norm = v.norm();
    if (!(norm > 0.0) || !(std::abs(v(2)) > 1e-12 * norm)) return false;
    v /= norm;
    out.centre = Eigen::Vector2d(v(0) / v(2), v(1) / v(2));
    // The pair from M deflated by v (B = Q₂ᵀ M Q₂ with [v Q₂] orthonormal): a near-double root
    // read off the cubic is only good to √ε, off B's entries to ε.
    const int least = std::abs(v(0)) <= std::abs(v(1)) && std::abs(v(0)) <= std::abs(v(2)) ? 0
                      : std::abs(v(1)) <= std::abs(v(2))                                   ? 1
                                                                                           : 2;
    const Eigen::Vector3d q1 = v.cross(Eigen::Vector3d::Unit(least)).normalized();
    const Eigen::Vector3d q2 = v.cross(q1);
    const double b00 = q1.dot(M * q1), b01 = q1.dot(M * q2), b10 = q2.dot(M * q1), b11 = q2.dot(M * q2);
    const double pair_mean = 0.5 * (b00 + b11);
    const double half_diff = 0.5 * (b00 - b11);
    const double pair_gap = 2.0 * std::sqrt(std::abs(half_diff * half_diff + b01 * b10));  // |λj − λk|, real or complex
    out.ratio_sq = pair_mean != 0.0 ? apart / pair_mean : 0.0;
    out.degeneracy = pair_gap / std::max(1e-300, std::abs(apart - pair_mean));
    return std::isfinite(out.centre.x()) && std::isfinite(out.centre.y());
}

double conic_distance(const Conic& conic, const Eigen::Vector2d& p) {
    const Eigen::Vector3d x(p.x(), p.y(), 1.0);
    const Eigen::Vector3d g = conic.C * x;
    const double grad = 2.0 * std::hypot(g(0), g(1));
    return grad > 0.0 ? x.dot(g) / grad : INFINITY;
}

}  // namespace teleaid
