#include "teleaid/geometry/homography.hpp"

#include <cmath>

#include <Eigen/LU>

namespace teleaid {

bool homography_4pt(const std::array<Eigen::Vector2d, 4>& src, const std::array<Eigen::Vector2d, 4>& dst,
                    Eigen::Matrix3d& H) {
    Eigen::Matrix<double, 8, 8> A;
    Eigen::Matrix<double, 8, 1> b;
    for (int i = 0; i < 4; ++i) {
        const double X = src[i].x(), Y = src[i].y(), u = dst[i].x(), v = dst[i].y();
        A.row(2 * i) << X, Y, 1, 0, 0, 0, -u * X, -u * Y;
        A.row(2 * i + 1) << 0, 0, 0, X, Y, 1, -v * X, -v * Y;
        b(2 * i) = u;
        b(2 * i + 1) = v;
    }
    Eigen::FullPivLU<Eigen::Matrix<double, 8, 8>> lu(A);
    if (!lu.isInvertible()) return false;
    const Eigen::Matrix<double, 8, 1> h = lu.solve(b);
    H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
    return std::isfinite(H.sum());
}

Eigen::Vector2d apply_homography(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
    const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
    return q.head<2>() / q.z();
}

}  // namespace teleaid
