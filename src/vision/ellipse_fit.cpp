#include "teleaid/vision/ellipse_fit.hpp"

#include <cmath>
#include <complex>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace teleaid {

void EllipseFitter::add(const Eigen::Vector2d& p) {
    const Eigen::Vector2d q = to_local(p);
    const Eigen::Vector3d d1(q.x() * q.x(), q.x() * q.y(), q.y() * q.y());
    const Eigen::Vector3d d2(q.x(), q.y(), 1.0);
    s1_ += d1 * d1.transpose();
    s2_ += d1 * d2.transpose();
    s3_ += d2 * d2.transpose();
    ++n_;
}

bool EllipseFitter::fit(Conic& local_conic) const {
    if (n_ < 6) return false;
    Eigen::FullPivLU<Eigen::Matrix3d> lu3(s3_);
    if (!lu3.isInvertible()) return false;
    const Eigen::Matrix3d T = -lu3.inverse() * s2_.transpose();
    const Eigen::Matrix3d M = s1_ + s2_ * T;
    // Premultiply by C1⁻¹ of the constraint 4ac − b² = 1.
    Eigen::Matrix3d Mc;
    Mc.row(0) = M.row(2) / 2.0;
    Mc.row(1) = -M.row(1);
    Mc.row(2) = M.row(0) / 2.0;
    Eigen::EigenSolver<Eigen::Matrix3d> es(Mc);
    if (es.info() != Eigen::Success) return false;
    int best = -1;
    double best_cond = 0.0;
    Eigen::Vector3d a1;
    for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d v = es.eigenvectors().col(i).real();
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
    const Eigen::Vector2d l = es.eigenvalues();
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
    Eigen::FullPivLU<Eigen::Matrix3d> lu(inner.C);
    if (!lu.isInvertible()) return false;
    const Eigen::Matrix3d M = lu.inverse() * outer.C;
    Eigen::EigenSolver<Eigen::Matrix3d> es(M);
    if (es.info() != Eigen::Success) return false;
    const auto ev = es.eigenvalues();
    // The eigenvalue that stands apart: the largest distance to its nearest neighbour.
    int apart = -1;
    double best = -1.0;
    for (int i = 0; i < 3; ++i) {
        if (std::abs(ev(i).imag()) > 1e-9 * std::abs(ev(i))) continue;
        double nearest = INFINITY;
        for (int j = 0; j < 3; ++j)
            if (j != i) nearest = std::min(nearest, std::abs(ev(i) - ev(j)));
        if (nearest > best) {
            best = nearest;
            apart = i;
        }
    }
    if (apart < 0) return false;
    const Eigen::Vector3cd v = es.eigenvectors().col(apart);
    if (std::abs(v(2)) < 1e-12) return false;
    out.centre = Eigen::Vector2d((v(0) / v(2)).real(), (v(1) / v(2)).real());
    const int j = (apart + 1) % 3, k = (apart + 2) % 3;
    const std::complex<double> pair_mean = 0.5 * (ev(j) + ev(k));
    out.ratio_sq = std::abs(pair_mean) > 0.0 ? (ev(apart) / pair_mean).real() : 0.0;
    out.degeneracy = std::abs(ev(j) - ev(k)) / std::max(1e-300, std::abs(ev(apart) - pair_mean));
    return std::isfinite(out.centre.x()) && std::isfinite(out.centre.y());
}

double conic_distance(const Conic& conic, const Eigen::Vector2d& p) {
    const Eigen::Vector3d x(p.x(), p.y(), 1.0);
    const Eigen::Vector3d g = conic.C * x;
    const double grad = 2.0 * std::hypot(g(0), g(1));
    return grad > 0.0 ? x.dot(g) / grad : INFINITY;
}

}  // namespace teleaid
