#include "teleaid/vision/planar_pose.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace teleaid {

namespace {

// Hartley normalisation: centroid to the origin, mean distance √2.
Eigen::Matrix3d normalising_transform(std::span<const Eigen::Vector2d> pts) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : pts) mean += p;
    mean /= double(pts.size());
    double dist = 0.0;
    for (const auto& p : pts) dist += (p - mean).norm();
    dist /= double(pts.size());
    const double s = dist > 0.0 ? std::sqrt(2.0) / dist : 1.0;
    Eigen::Matrix3d T;
    T << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
    return T;
}

// Rotation taking the unit vector along `a` onto +z (IPPE's Rv, transposed use below).
Eigen::Matrix3d rotate_onto_z(const Eigen::Vector3d& a_in) {
    const Eigen::Vector3d a = a_in.normalized();
    const double c = a.z();
    Eigen::Matrix3d R;
    if (std::abs(1.0 + c) < 1e-12) {
        R << 1, 0, 0, 0, 1, 0, 0, 0, -1;
        return R;
    }
    const double d = 1.0 / (1.0 + c);
    const double ax = a.x(), ay = a.y();
    R << 1.0 - ax * ax * d, -ax * ay * d, -ax, -ax * ay * d, 1.0 - ay * ay * d, -ay, ax, ay,
        1.0 - (ax * ax + ay * ay) * d;
    return R;
}

// Best translation for rotation R (linear least squares on the projection equations).
Eigen::Vector3d translation_for(const Eigen::Matrix3d& R, std::span<const Eigen::Vector3d> model,
                                std::span<const Eigen::Vector2d> xy) {
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < model.size(); ++i) {
        const Eigen::Vector3d q = R * model[i];
        const double x = xy[i].x(), y = xy[i].y();
        const Eigen::Vector3d a1(1, 0, -x), a2(0, 1, -y);
        const double b1 = x * q.z() - q.x(), b2 = y * q.z() - q.y();
        AtA += a1 * a1.transpose() + a2 * a2.transpose();
        Atb += a1 * b1 + a2 * b2;
    }
    return AtA.ldlt().solve(Atb);
}

}  // namespace

bool homography_dlt(std::span<const Eigen::Vector2d> model, std::span<const Eigen::Vector2d> image,
                    Eigen::Matrix3d& H) {
    const std::size_t n = model.size();
    if (n < 4 || n != image.size() || n > kMaxPosePoints) return false;
    const Eigen::Matrix3d Tm = normalising_transform(model), Ti = normalising_transform(image);
    Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d X = Tm * Eigen::Vector3d(model[i].x(), model[i].y(), 1.0);
        const Eigen::Vector3d x = Ti * Eigen::Vector3d(image[i].x(), image[i].y(), 1.0);
        Eigen::Matrix<double, 9, 1> r1, r2;
        r1 << 0, 0, 0, -X(0), -X(1), -X(2), x(1) * X(0), x(1) * X(1), x(1) * X(2);
        r2 << X(0), X(1), X(2), 0, 0, 0, -x(0) * X(0), -x(0) * X(1), -x(0) * X(2);
        AtA += r1 * r1.transpose() + r2 * r2.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(AtA);
    if (es.info() != Eigen::Success) return false;
    // A unique homography leaves a one-dimensional null space; collinear points leave more.
    if (!(es.eigenvalues()(1) > 1e-10 * es.eigenvalues()(8))) return false;
    const Eigen::Matrix<double, 9, 1> h = es.eigenvectors().col(0);
    Eigen::Matrix3d Hn;
    Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
    H = Ti.inverse() * Hn * Tm;
    if (std::abs(H(2, 2)) < 1e-15) return false;
    H /= H(2, 2);
    return std::isfinite(H.sum());
}

bool ippe_solutions(std::span<const Eigen::Vector3d> model, std::span<const Eigen::Vector2d> normalized,
                    Transform& first, Transform& second) {
    const std::size_t n = model.size();
    if (n < 4 || n > kMaxPosePoints || normalized.size() != n) return false;
    // Centre the model so the Jacobian is taken at the points' middle.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : model) mean += p;
    mean /= double(n);
    Eigen::Vector2d centred[kMaxPosePoints];
    Eigen::Vector3d centred3[kMaxPosePoints];
    for (std::size_t i = 0; i < n; ++i) {
        centred[i] = (model[i] - mean).head<2>();
        centred3[i] = model[i] - mean;
        centred3[i].z() = 0.0;
    }
    Eigen::Matrix3d H;
    if (!homography_dlt({centred, n}, normalized, H)) return false;
    const double p = H(0, 2), q = H(1, 2);
    Eigen::Matrix2d J;
    J << H(0, 0) - H(2, 0) * p, H(0, 1) - H(2, 1) * p, H(1, 0) - H(2, 0) * q, H(1, 1) - H(2, 1) * q;

    const Eigen::Matrix3d Rv = rotate_onto_z(Eigen::Vector3d(p, q, 1.0)).transpose();
    Eigen::Matrix2d B;
    B << Rv(0, 0) - p * Rv(2, 0), Rv(0, 1) - p * Rv(2, 1), Rv(1, 0) - q * Rv(2, 0), Rv(1, 1) - q * Rv(2, 1);
    if (std::abs(B.determinant()) < 1e-15) return false;
    const Eigen::Matrix2d A = B.inverse() * J;
    const Eigen::Matrix2d AtA = A.transpose() * A;
    const double gamma2 =
        0.5 * (AtA(0, 0) + AtA(1, 1) + std::sqrt(std::pow(AtA(0, 0) - AtA(1, 1), 2) + 4.0 * AtA(0, 1) * AtA(0, 1)));
    if (!(gamma2 > 1e-30)) return false;
    const Eigen::Matrix2d Rt = A / std::sqrt(gamma2);
    const double b0 = std::sqrt(std::max(0.0, 1.0 - Rt(0, 0) * Rt(0, 0) - Rt(1, 0) * Rt(1, 0)));
    double b1 = std::sqrt(std::max(0.0, 1.0 - Rt(0, 1) * Rt(0, 1) - Rt(1, 1) * Rt(1, 1)));
    if (-Rt(0, 0) * Rt(0, 1) - Rt(1, 0) * Rt(1, 1) < 0.0) b1 = -b1;

    auto complete = [&](double s) {
        const Eigen::Vector3d c0(Rt(0, 0), Rt(1, 0), s * b0), c1(Rt(0, 1), Rt(1, 1), s * b1);
        Eigen::Matrix3d C;
        C.col(0) = c0;
        C.col(1) = c1;
        C.col(2) = c0.cross(c1);
        Eigen::Matrix3d R = Rv * C;
        // Re-orthonormalise (the 2×2 block is only approximately a rotation's).
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
        R = svd.matrixU() * svd.matrixV().transpose();
        if (R.determinant() < 0.0) R.col(2) *= -1.0;
        const Eigen::Vector3d t_centred = translation_for(R, {centred3, n}, normalized);
        return make_transform(R, t_centred - R * mean);
    };
    first = complete(1.0);
    second = complete(-1.0);
    return std::isfinite(first.matrix().sum()) && std::isfinite(second.matrix().sum());
}

double reprojection_rms(const CameraModel& camera, std::span<const Eigen::Vector3d> model,
                        std::span<const Eigen::Vector2d> points_px, const Transform& T) {
    double sum = 0.0;
    for (std::size_t i = 0; i < model.size(); ++i) {
        const Eigen::Vector3d pc = T * model[i];
        if (pc.z() <= 0.0) return INFINITY;
        sum += (camera.project(pc) - points_px[i]).squaredNorm();
    }
    return std::sqrt(sum / double(model.size()));
}

double refine_pose(const CameraModel& camera, std::span<const Eigen::Vector3d> model,
                   std::span<const Eigen::Vector2d> points_px, Transform& T, int max_iterations, int* iterations) {
    const std::size_t n = model.size();
    auto residuals = [&](const Transform& X, Eigen::Matrix<double, 2 * kMaxPosePoints, 1>& r) -> double {
        double s = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            const Eigen::Vector3d pc = X * model[i];
            if (pc.z() <= 1e-6) return INFINITY;
            const Eigen::Vector2d e = camera.project(pc) - points_px[i];
            r.segment<2>(2 * i) = e;
            s += e.squaredNorm();
        }
        return s;
    };
    auto apply = [](const Transform& X, const Eigen::Matrix<double, 6, 1>& delta) {
        // Left increments: rotation vector in the camera frame, then translation.
        return make_transform(rotation_from_vector(delta.head<3>()) * X.linear(), X.translation() + delta.tail<3>());
    };
    Eigen::Matrix<double, 2 * kMaxPosePoints, 1> r = Eigen::Matrix<double, 2 * kMaxPosePoints, 1>::Zero();
    Eigen::Matrix<double, 2 * kMaxPosePoints, 1> rp = r;
    double cost = residuals(T, r);
    if (!std::isfinite(cost)) return INFINITY;
    double lambda = 1e-3;
    int it = 0;
    for (; it < max_iterations; ++it) {
        // Jacobian by central differences: steps small against mm and radians, large against
        // double rounding.
        Eigen::Matrix<double, 2 * kMaxPosePoints, 6> Jm = Eigen::Matrix<double, 2 * kMaxPosePoints, 6>::Zero();
        const double depth = std::max(1.0, std::abs(T.translation().z()));
        for (int k = 0; k < 6; ++k) {
            const double h = k < 3 ? 1e-6 : 1e-6 * depth;
            Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
            d(k) = h;
            Eigen::Matrix<double, 2 * kMaxPosePoints, 1> ra = r, rb = r;
            if (!std::isfinite(residuals(apply(T, d), ra)) || !std::isfinite(residuals(apply(T, -d), rb)))
                return INFINITY;
            Jm.col(k) = (ra - rb) / (2.0 * h);
        }
        const Eigen::Matrix<double, 6, 6> JtJ = Jm.transpose() * Jm;
        const Eigen::Matrix<double, 6, 1> g = Jm.transpose() * r;
        bool improved = false;
        Eigen::Matrix<double, 6, 1> step;
        for (int tries = 0; tries < 10; ++tries) {
            Eigen::Matrix<double, 6, 6> Aug = JtJ;
            Aug.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
            step = -Aug.ldlt().solve(g);
            const Transform Tn = apply(T, step);
            const double cn = residuals(Tn, rp);
            if (std::isfinite(cn) && cn <= cost) {
                T = Tn;
                r = rp;
                const double drop = cost - cn;
                cost = cn;
                lambda = std::max(1e-9, lambda * 0.2);
                improved = true;
                if (drop < 1e-14 * (1.0 + cost)) it = max_iterations;  // converged
                break;
            }
            lambda *= 10.0;
        }
        if (!improved) break;
        if (step.head<3>().norm() < 1e-12 && step.tail<3>().norm() < 1e-9) break;
    }
    if (iterations) *iterations = it;
    return std::sqrt(cost / double(n));
}

bool estimate_planar_pose(const CameraModel& camera, std::span<const Eigen::Vector3d> model,
                          std::span<const Eigen::Vector2d> points_px, const PoseParams& params, PlanarPose& out) {
    const std::size_t n = model.size();
    if (n < 4 || n > kMaxPosePoints || points_px.size() != n) return false;
    Eigen::Vector2d xy[kMaxPosePoints];
    for (std::size_t i = 0; i < n; ++i)
        if (!camera.normalized_from_pixel(points_px[i], xy[i])) return false;
    // The points must span an area, not a line (a target seen edge-on has no pose).
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < n; ++i) mean += xy[i] / double(n);
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (std::size_t i = 0; i < n; ++i) cov += (xy[i] - mean) * (xy[i] - mean).transpose();
    const Eigen::Vector2d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues();
    if (!(spread(0) > 1e-6 * spread(1))) return false;
    Transform a, b;
    if (!ippe_solutions(model, {xy, n}, a, b)) return false;
    const double seed_rms_a = reprojection_rms(camera, model, points_px, a);
    const double seed_rms_b = reprojection_rms(camera, model, points_px, b);
    int it_a = 0, it_b = 0;
    const double rms_a =
        std::isfinite(seed_rms_a) ? refine_pose(camera, model, points_px, a, params.max_iterations, &it_a) : INFINITY;
    const double rms_b =
        std::isfinite(seed_rms_b) ? refine_pose(camera, model, points_px, b, params.max_iterations, &it_b) : INFINITY;
    if (!std::isfinite(rms_a) && !std::isfinite(rms_b)) return false;
    const bool a_wins = rms_a <= rms_b;
    out.T_camera_target = a_wins ? a : b;
    out.rms_px = a_wins ? rms_a : rms_b;
    out.alternative = a_wins ? b : a;
    out.iterations = a_wins ? it_a : it_b;
    const double angle = rotation_angle_between(a.linear(), b.linear());
    out.distinct_minima = std::isfinite(rms_a) && std::isfinite(rms_b) && angle > 1e-4;
    out.alternative_rms_px = out.distinct_minima ? (a_wins ? rms_b : rms_a) : (a_wins ? seed_rms_b : seed_rms_a);
    return out.T_camera_target.translation().z() > 0.0;
}

}  // namespace teleaid
