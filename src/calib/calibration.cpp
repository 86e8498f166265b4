#include "teleaid/calib/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace teleaid {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Intrinsics = std::array<double, kCalibParams>;

CameraModel camera_of(const Intrinsics& k, int width, int height) {
    CameraModel c;
    c.width = width;
    c.height = height;
    c.fx = k[kFx];
    c.fy = k[kFy];
    c.cx = k[kCx];
    c.cy = k[kCy];
    c.distortion = {k[kK1], k[kK2], k[kP1], k[kP2], k[kK3]};
    return c;
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
    Eigen::Matrix3d S;
    S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return S;
}

// Projection of a model point with its Jacobians: on the intrinsics (2×9, all parameters) and on
// the pose (2×6: a rotation increment δω applied as R ← exp(δω) R, then t).
bool project(const CameraModel& cam, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& P,
             Eigen::Vector2d& uv, Eigen::Matrix<double, 2, kCalibParams>* J_intr, Eigen::Matrix<double, 2, 6>* J_pose) {
    const Eigen::Vector3d RP = R * P;
    const Eigen::Vector3d Pc = RP + t;
    if (!(Pc.z() > 1e-9)) return false;
    const double iz = 1.0 / Pc.z();
    const double x = Pc.x() * iz, y = Pc.y() * iz;
    Eigen::Matrix2d JD;
    const Eigen::Vector2d d = cam.distort_normalized(Eigen::Vector2d(x, y), JD);
    uv = Eigen::Vector2d(cam.fx * d.x() + cam.cx, cam.fy * d.y() + cam.cy);
    if (J_intr) {
        const double r2 = x * x + y * y, r4 = r2 * r2;
        auto& J = *J_intr;
        J.setZero();
        J(0, kFx) = d.x();
        J(1, kFy) = d.y();
        J(0, kCx) = 1.0;
        J(1, kCy) = 1.0;
        J(0, kK1) = cam.fx * x * r2;
        J(1, kK1) = cam.fy * y * r2;
        J(0, kK2) = cam.fx * x * r4;
        J(1, kK2) = cam.fy * y * r4;
        J(0, kP1) = cam.fx * 2.0 * x * y;
        J(1, kP1) = cam.fy * (r2 + 2.0 * y * y);
        J(0, kP2) = cam.fx * (r2 + 2.0 * x * x);
        J(1, kP2) = cam.fy * 2.0 * x * y;
        J(0, kK3) = cam.fx * x * r4 * r2;
        J(1, kK3) = cam.fy * y * r4 * r2;
    }
    if (J_pose) {
        Eigen::Matrix<double, 2, 3> dxy;
        dxy << iz, 0.0, -x * iz, 0.0, iz, -y * iz;
        const Eigen::Matrix<double, 2, 3> duv = Eigen::Vector2d(cam.fx, cam.fy).asDiagonal() * JD * dxy;
        J_pose->leftCols<3>() = -duv * skew(RP);
        J_pose->rightCols<3>() = duv;
    }
    return std::isfinite(uv.x()) && std::isfinite(uv.y());
}

struct Problem {
    const std::vector<CalibrationView>& views;
    const GridTarget& target;
    int width, height;
    std::vector<std::vector<std::uint8_t>> inlier;  // per view, per point
};

struct State {
    Intrinsics k{};
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::Vector3d> t;
};

// Sum of squared residuals (px²) over inliers; +∞ if a point falls behind the camera.
double cost_of(const Problem& pb, const State& s, int* points = nullptr) {
    const CameraModel cam = camera_of(s.k, pb.width, pb.height);
    double sum = 0.0;
    int n = 0;
    for (std::size_t v = 0; v < pb.views.size(); ++v) {
        const CalibrationView& view = pb.views[v];
        for (std::size_t i = 0; i < view.ids.size(); ++i) {
            if (!pb.inlier[v][i]) continue;
            Eigen::Vector2d uv;
            if (!project(cam, s.R[v], s.t[v], pb.target.points_mm[static_cast<std::size_t>(view.ids[i])], uv, nullptr,
                         nullptr))
                return std::numeric_limits<double>::infinity();
            sum += (uv - view.points_px[i]).squaredNorm();
            ++n;
        }
    }
    if (points) *points = n;
    return sum;
}

struct Normal {
    Eigen::MatrixXd U;                            // nf × nf
    Eigen::VectorXd gu;                           // nf
    std::vector<Eigen::Matrix<double, 6, 6>> V;   // per view
    std::vector<Eigen::Matrix<double, 6, 1>> gv;  // per view
    std::vector<Eigen::MatrixXd> W;               // nf × 6 per view
};

void build_normal(const Problem& pb, const State& s, const std::vector<int>& free, Normal& N) {
    const int nf = static_cast<int>(free.size());
    const CameraModel cam = camera_of(s.k, pb.width, pb.height);
    N.U = Eigen::MatrixXd::Zero(nf, nf);
    N.gu = Eigen::VectorXd::Zero(nf);
    N.V.assign(pb.views.size(), Eigen::Matrix<double, 6, 6>::Zero());
    N.gv.assign(pb.views.size(), Eigen::Matrix<double, 6, 1>::Zero());
    N.W.assign(pb.views.size(), Eigen::MatrixXd::Zero(nf, 6));
    Eigen::Matrix<double, 2, kCalibParams> Ji;
    Eigen::Matrix<double, 2, 6> Jp;
    Eigen::MatrixXd Jf(2, nf);
    for (std::size_t v = 0; v < pb.views.size(); ++v) {
        const CalibrationView& view = pb.views[v];
        for (std::size_t i = 0; i < view.ids.size(); ++i) {
            if (!pb.inlier[v][i]) continue;
            Eigen::Vector2d uv;
            if (!project(cam, s.R[v], s.t[v], pb.target.points_mm[static_cast<std::size_t>(view.ids[i])], uv, &Ji, &Jp))
                continue;
            const Eigen::Vector2d r = uv - view.points_px[i];
            for (int f = 0; f < nf; ++f) Jf.col(f) = Ji.col(free[static_cast<std::size_t>(f)]);
            N.U.noalias() += Jf.transpose() * Jf;
            N.gu.noalias() += Jf.transpose() * r;
            N.V[v].noalias() += Jp.transpose() * Jp;
            N.gv[v].noalias() += Jp.transpose() * r;
            N.W[v].noalias() += Jf.transpose() * Jp;
        }
    }
}

// The reduced (Schur complement) system on the intrinsics for damping λ.
Eigen::MatrixXd schur(const Normal& N, double lambda, std::vector<Eigen::Matrix<double, 6, 6>>& Vinv) {
    Eigen::MatrixXd S = N.U;
    S.diagonal() += lambda * N.U.diagonal();
    Vinv.resize(N.V.size());
    for (std::size_t v = 0; v < N.V.size(); ++v) {
        Eigen::Matrix<double, 6, 6> Vd = N.V[v];
        Vd.diagonal() += lambda * N.V[v].diagonal();
        Vd.diagonal().array() += 1e-12 * (1.0 + Vd.diagonal().array());
        Vinv[v] = Vd.inverse();
        if (S.size() > 0) S.noalias() -= N.W[v] * Vinv[v] * N.W[v].transpose();
    }
    return S;
}

// Levenberg–Marquardt over the free intrinsics and every view's pose. Returns the iterations.
int levenberg_marquardt(const Problem& pb, State& s, const std::vector<int>& free, int max_iterations) {
    double cost = cost_of(pb, s);
    if (!std::isfinite(cost)) return 0;
    double lambda = 1e-3;
    Normal N;
    std::vector<Eigen::Matrix<double, 6, 6>> Vinv;
    int it = 0;
    bool rebuild = true;
    for (; it < max_iterations; ++it) {
        if (rebuild) build_normal(pb, s, free, N);
        const Eigen::MatrixXd S = schur(N, lambda, Vinv);
        Eigen::VectorXd du = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(free.size()));
        if (!free.empty()) {
            Eigen::VectorXd rhs = -N.gu;
            for (std::size_t v = 0; v < N.V.size(); ++v) rhs.noalias() += N.W[v] * Vinv[v] * N.gv[v];
            du = S.ldlt().solve(rhs);
            if (!du.allFinite()) du = S.fullPivLu().solve(rhs);
        }
        State trial = s;
        for (std::size_t f = 0; f < free.size(); ++f)
            trial.k[static_cast<std::size_t>(free[f])] += du(static_cast<Eigen::Index>(f));
        double step = du.squaredNorm();
        for (std::size_t v = 0; v < N.V.size(); ++v) {
            Eigen::Matrix<double, 6, 1> rhs = -N.gv[v];
            if (!free.empty()) rhs.noalias() -= N.W[v].transpose() * du;
            const Eigen::Matrix<double, 6, 1> dv = Vinv[v] * rhs;
            step += dv.squaredNorm();
            trial.R[v] = rotation_from_vector(dv.head<3>()) * s.R[v];
            trial.t[v] += dv.tail<3>();
        }
        const double c = cost_of(pb, trial);
        if (std::isfinite(c) && c < cost) {
            const double gain = (cost - c) / std::max(cost, 1e-300);
            s = std::move(trial);
            cost = c;
            lambda = std::max(lambda * 0.3, 1e-12);
            rebuild = true;
            if (gain < 1e-12 || step < 1e-24) break;
        } else {
            lambda *= 10.0;
            rebuild = false;
            if (lambda > 1e12) break;
        }
    }
    return it + 1;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
    if (R.determinant() < 0.0) {
        Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
        D(2, 2) = -1.0;
        R = svd.matrixU() * D * svd.matrixV().transpose();
    }
    return R;
}

// A view's pose from its homography in normalised coordinates (camera known).
bool pose_from_points(const CameraModel& cam, const CalibrationView& view, const GridTarget& target, Eigen::Matrix3d& R,
                      Eigen::Vector3d& t) {
    std::vector<Eigen::Vector2d> model, norm;
    for (std::size_t i = 0; i < view.ids.size(); ++i) {
        Eigen::Vector2d xy;
        if (!cam.normalized_from_pixel(view.points_px[i], xy)) continue;
        model.push_back(target.points_mm[static_cast<std::size_t>(view.ids[i])].head<2>());
        norm.push_back(xy);
    }
    Eigen::Matrix3d H;
    if (!fit_homography(model, norm, H)) return false;
    const double scale = 2.0 / (H.col(0).norm() + H.col(1).norm());
    H *= scale;
    if (H(2, 2) < 0.0) H = -H;  // the target in front of the camera
    Eigen::Matrix3d M;
    M.col(0) = H.col(0);
    M.col(1) = H.col(1);
    M.col(2) = H.col(0).cross(H.col(1));
    R = nearest_rotation(M);
    t = H.col(2);
    return R.allFinite() && t.allFinite() && t.z() > 0.0;
}

// Principal point at the image centre, no skew: fx, fy from the orthogonality of each
// homography's rotation columns (OpenCV's initialisation); the fallback when Zhang's fails.
bool centred_intrinsics(const std::vector<Eigen::Matrix3d>& Hs, int width, int height, Eigen::Matrix3d& K) {
    const double s = 0.5 * std::max(width, height), cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
    Eigen::Matrix3d N;
    N << 1 / s, 0, -cx / s, 0, 1 / s, -cy / s, 0, 0, 1;
    Eigen::MatrixXd A(2 * Hs.size(), 2);
    Eigen::VectorXd b(2 * Hs.size());
    for (std::size_t i = 0; i < Hs.size(); ++i) {
        Eigen::Matrix3d H = N * Hs[i];
        H /= H.norm();
        const Eigen::Vector3d h1 = H.col(0), h2 = H.col(1);
        A.row(2 * i) << h1.x() * h2.x(), h1.y() * h2.y();
        b(2 * i) = -h1.z() * h2.z();
        A.row(2 * i + 1) << h1.x() * h1.x() - h2.x() * h2.x(), h1.y() * h1.y() - h2.y() * h2.y();
        b(2 * i + 1) = -(h1.z() * h1.z() - h2.z() * h2.z());
    }
    const Eigen::Vector2d ab = A.colPivHouseholderQr().solve(b);
    if (!(ab.x() > 0.0) || !(ab.y() > 0.0)) return false;
    K << s / std::sqrt(ab.x()), 0, cx, 0, s / std::sqrt(ab.y()), cy, 0, 0, 1;
    return K.allFinite();
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
}

std::string fmt(const char* f, double a, double b = 0.0) {
    char buf[256];
    std::snprintf(buf, sizeof buf, f, a, b);
    return buf;
}

void coverage_warnings(const Problem& pb, CalibrationResult& res, const CalibrationOptions& opt) {
    const int nviews = static_cast<int>(res.views.size());
    if (nviews < opt.recommended_views)
        res.warnings.push_back("only " + std::to_string(nviews) + " views: " + std::to_string(opt.recommended_views) +
                               "-25 views, tilted in different directions, give a reliable calibration");
    int tilted = 0;
    std::vector<double> directions;
    for (std::size_t v = 0; v < res.views.size(); ++v) {
        if (res.views[v].tilt_deg < 20.0) continue;
        ++tilted;
        const Eigen::Vector3d n = res.views[v].T_camera_target.linear().col(2);
        directions.push_back(std::atan2(n.y(), n.x()));
    }
    bool spread = false;
    for (std::size_t i = 0; i < directions.size() && !spread; ++i)
        for (std::size_t j = i + 1; j < directions.size() && !spread; ++j) {
            double d = std::fmod(std::abs(directions[i] - directions[j]), std::numbers::pi);
            d = std::min(d, std::numbers::pi - d);
            spread = d > 30.0 * std::numbers::pi / 180.0;
        }
    if (tilted < 3)
        res.warnings.push_back("only " + std::to_string(tilted) +
                               " views tilted by 20° or more: without tilt the focal length and the principal point "
                               "are poorly determined");
    else if (!spread)
        res.warnings.push_back("every view is tilted about the same axis: tilt the grid in other directions too");
    // Corners: the outer fifth of the image at each corner.
    const char* names[4] = {"top-left", "top-right", "bottom-left", "bottom-right"};
    bool seen[4] = {false, false, false, false};
    for (std::size_t v = 0; v < pb.views.size(); ++v)
        for (std::size_t i = 0; i < pb.views[v].points_px.size(); ++i) {
            if (!pb.inlier[v][i]) continue;
            const Eigen::Vector2d& p = pb.views[v].points_px[i];
            const int cx = p.x() < 0.2 * pb.width ? 0 : p.x() > 0.8 * pb.width ? 1 : -1;
            const int cy = p.y() < 0.2 * pb.height ? 0 : p.y() > 0.8 * pb.height ? 1 : -1;
            if (cx >= 0 && cy >= 0) seen[cy * 2 + cx] = true;
        }
    for (int c = 0; c < 4; ++c)
        if (!seen[c])
            res.warnings.push_back(std::string("no circle was seen in the ") + names[c] +
                                   " corner of the image (its outer fifth): the distortion there is extrapolated");
    if (res.stddev[kFx] > 0.002 * res.camera.fx)
        res.warnings.push_back(fmt("fx is uncertain (σ %.2f px): add tilted views", res.stddev[kFx]));
    if (res.stddev[kK1] > 0.01)
        res.warnings.push_back(fmt("k1 is uncertain (σ %.4f): add views near the image corners", res.stddev[kK1]));
    if (res.rms_px > 0.3)
        res.warnings.push_back(
            fmt("reprojection RMS %.3f px is high: check focus, the print's flatness, or the lens model", res.rms_px));
    if (res.outliers > 0.02 * (res.points + res.outliers))
        res.warnings.push_back(std::to_string(res.outliers) + " points were dropped as outliers");
}

}  // namespace

bool fit_homography(const std::vector<Eigen::Vector2d>& model, const std::vector<Eigen::Vector2d>& image,
                    Eigen::Matrix3d& H) {
    const std::size_t n = model.size();
    if (n < 4 || image.size() != n) return false;
    const auto normaliser = [](const std::vector<Eigen::Vector2d>& p) {
        Eigen::Vector2d m = Eigen::Vector2d::Zero();
        for (const auto& q : p) m += q / static_cast<double>(p.size());
        double d = 0.0;
        for (const auto& q : p) d += (q - m).norm() / static_cast<double>(p.size());
        const double s = d > 0.0 ? std::sqrt(2.0) / d : 1.0;
        Eigen::Matrix3d T;
        T << s, 0, -s * m.x(), 0, s, -s * m.y(), 0, 0, 1;
        return T;
    };
    const Eigen::Matrix3d Tm = normaliser(model), Ti = normaliser(image);
    Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d X = Tm * Eigen::Vector3d(model[i].x(), model[i].y(), 1.0);
        const Eigen::Vector3d x = Ti * Eigen::Vector3d(image[i].x(), image[i].y(), 1.0);
        Eigen::Matrix<double, 9, 1> r1, r2;
        r1 << X(0), X(1), X(2), 0, 0, 0, -x(0) * X(0), -x(0) * X(1), -x(0) * X(2);
        r2 << 0, 0, 0, X(0), X(1), X(2), -x(1) * X(0), -x(1) * X(1), -x(1) * X(2);
        AtA += r1 * r1.transpose() + r2 * r2.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(AtA);
    if (es.info() != Eigen::Success || !(es.eigenvalues()(1) > 1e-12 * es.eigenvalues()(8))) return false;
    const Eigen::Matrix<double, 9, 1> h = es.eigenvectors().col(0);
    Eigen::Matrix3d Hn;
    Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
    H = Ti.inverse() * Hn * Tm;
    if (std::abs(H(2, 2)) > 1e-300) H /= H(2, 2);
    return H.allFinite();
}

bool zhang_intrinsics(const std::vector<Eigen::Matrix3d>& Hs, int width, int height, Eigen::Matrix3d& K) {
    if (Hs.size() < 3) return false;
    // Pixel coordinates centred and scaled to ±1 for conditioning; K keeps its form under this.
    const double s = 0.5 * std::max(width, height);
    Eigen::Matrix3d N;
    N << 1 / s, 0, -0.5 * width / s, 0, 1 / s, -0.5 * height / s, 0, 0, 1;
    Eigen::MatrixXd V(2 * Hs.size() + 1, 6);
    for (std::size_t i = 0; i < Hs.size(); ++i) {
        Eigen::Matrix3d H = N * Hs[i];
        H /= H.norm();
        const auto v = [&](int a, int b) {
            Eigen::Matrix<double, 1, 6> r;
            r << H(0, a) * H(0, b), H(0, a) * H(1, b) + H(1, a) * H(0, b), H(1, a) * H(1, b),
                H(2, a) * H(0, b) + H(0, a) * H(2, b), H(2, a) * H(1, b) + H(1, a) * H(2, b), H(2, a) * H(2, b);
            return r;
        };
        V.row(static_cast<Eigen::Index>(2 * i)) = v(0, 1);
        V.row(static_cast<Eigen::Index>(2 * i + 1)) = v(0, 0) - v(1, 1);
    }
    // No skew: B12 = 0.
    V.row(V.rows() - 1) << 0, 1, 0, 0, 0, 0;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(V, Eigen::ComputeFullV);
    Eigen::Matrix<double, 6, 1> b = svd.matrixV().col(5);
    if (b(0) < 0.0) b = -b;
    const double B11 = b(0), B12 = b(1), B22 = b(2), B13 = b(3), B23 = b(4), B33 = b(5);
    const double den = B11 * B22 - B12 * B12;
    if (!(den > 0.0) || !(B11 > 0.0)) return false;
    const double v0 = (B12 * B13 - B11 * B23) / den;
    const double lambda = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
    if (!(lambda > 0.0)) return false;
    const double alpha = std::sqrt(lambda / B11), beta = std::sqrt(lambda * B11 / den);
    const double gamma = -B12 * alpha * alpha * beta / lambda;
    const double u0 = gamma * v0 / beta - B13 * alpha * alpha / lambda;
    Eigen::Matrix3d Kn;
    Kn << alpha, 0, u0, 0, beta, v0, 0, 0, 1;
    const Eigen::Matrix3d Kp = N.inverse() * Kn;
    // A sane camera only: principal point well inside, square-ish pixels.
    if (!Kp.allFinite() || Kp(0, 2) < 0.1 * width || Kp(0, 2) > 0.9 * width || Kp(1, 2) < 0.1 * height ||
        Kp(1, 2) > 0.9 * height || Kp(0, 0) / Kp(1, 1) > 1.5 || Kp(1, 1) / Kp(0, 0) > 1.5)
        return false;
    K = Kp;
    return true;
}

namespace {

// The views with enough circles; an error for a malformed one, or too few.
Result<std::vector<CalibrationView>> usable_views(const std::vector<CalibrationView>& views_in,
                                                  const GridTarget& target, const CalibrationOptions& opt) {
    std::vector<CalibrationView> views;
    for (const CalibrationView& v : views_in) {
        if (v.ids.size() != v.points_px.size()) return make_error(v.name + ": ids and points differ in number");
        for (int id : v.ids)
            if (id < 0 || id >= target.size()) return make_error(v.name + ": circle id out of the target's range");
        if (static_cast<int>(v.ids.size()) >= opt.min_points_per_view) views.push_back(v);
    }
    if (views.size() < 3)
        return make_error("only " + std::to_string(views.size()) + " views with " +
                          std::to_string(opt.min_points_per_view) +
                          " or more circles: calibration needs at least 3 (10-25 recommended)");
    return views;
}

// The starting intrinsics: the given camera's, else Zhang's closed form from the views'
// homographies (or, where it is degenerate, with the principal point at the centre).
// Returns how they were found.
Result<std::string> initial_intrinsics(const std::vector<CalibrationView>& views, const GridTarget& target, int width,
                                       int height, const CalibrationOptions& opt, const CameraModel* initial,
                                       Intrinsics& k) {
    k.fill(0.0);
    if (initial) {
        k = {initial->fx,
             initial->fy,
             initial->cx,
             initial->cy,
             initial->distortion[0],
             initial->distortion[1],
             initial->distortion[2],
             initial->distortion[3],
             initial->distortion[4]};
        if (!opt.tangential) k[kP1] = k[kP2] = 0.0;
        if (!opt.k3) k[kK3] = 0.0;
        return std::string("given camera");
    }
    std::vector<Eigen::Matrix3d> Hs;
    for (const auto& v : views) {
        std::vector<Eigen::Vector2d> model;
        for (int id : v.ids) model.push_back(target.points_mm[static_cast<std::size_t>(id)].head<2>());
        Eigen::Matrix3d H;
        if (!fit_homography(model, v.points_px, H))
            return make_error(v.name + ": its points do not determine a homography");
        Hs.push_back(H);
    }
    Eigen::Matrix3d K;
    std::string how;
    if (zhang_intrinsics(Hs, width, height, K)) {
        how = "Zhang's closed form";
    } else if (centred_intrinsics(Hs, width, height, K)) {
        how = "principal point at the image centre (Zhang's closed form was degenerate)";
    } else {
        return make_error("the views do not determine the focal length: tilt the grid in different directions");
    }
    k[kFx] = K(0, 0);
    k[kFy] = K(1, 1);
    k[kCx] = K(0, 2);
    k[kCy] = K(1, 2);
    return how;
}

// Levenberg–Marquardt on everything free, then the outliers judged again, up to five rounds:
// beyond max(min, k·σ) with σ from the median residual (|r| of a 2-D Gaussian has median
// 1.1774 σ). Every point is judged against the new fit, so one the gross error had pulled away
// comes back once the error is gone. Returns the iterations.
int fit_with_outliers(Problem& pb, State& s, const std::vector<int>& free, const CalibrationOptions& opt) {
    const auto& views = pb.views;
    const GridTarget& target = pb.target;
    int iterations = 0;
    for (int round = 0; round < 5; ++round) {
        iterations += levenberg_marquardt(pb, s, free, opt.max_iterations);
        const CameraModel cam = camera_of(s.k, pb.width, pb.height);
        std::vector<double> norms;
        for (std::size_t v = 0; v < views.size(); ++v)
            for (std::size_t i = 0; i < views[v].ids.size(); ++i) {
                if (!pb.inlier[v][i]) continue;
                Eigen::Vector2d uv;
                project(cam, s.R[v], s.t[v], target.points_mm[static_cast<std::size_t>(views[v].ids[i])], uv, nullptr,
                        nullptr);
                norms.push_back((uv - views[v].points_px[i]).norm());
            }
        const double limit = std::max(opt.outlier_min_px, opt.outlier_sigmas * median(norms) / 1.1774);
        int changed = 0;
        for (std::size_t v = 0; v < views.size(); ++v)
            for (std::size_t i = 0; i < views[v].ids.size(); ++i) {
                Eigen::Vector2d uv;
                const bool ok =
                    project(cam, s.R[v], s.t[v], target.points_mm[static_cast<std::size_t>(views[v].ids[i])], uv,
                            nullptr, nullptr);
                const std::uint8_t in = ok && (uv - views[v].points_px[i]).norm() <= limit ? 1 : 0;
                changed += in != pb.inlier[v][i] ? 1 : 0;
                pb.inlier[v][i] = in;
            }
        if (changed == 0) break;
    }
    return iterations;
}

// Each view's pose, tilt, inliers and RMS at the fit (res.camera).
void report_views(const Problem& pb, const State& s, CalibrationResult& res) {
    const auto& views = pb.views;
    for (std::size_t v = 0; v < views.size(); ++v) {
        CalibrationViewResult vr;
        vr.name = views[v].name;
        vr.T_camera_target = make_transform(s.R[v], s.t[v]);
        vr.tilt_deg = std::acos(std::clamp(std::abs(s.R[v](2, 2)), 0.0, 1.0)) * 180.0 / std::numbers::pi;
        double sum = 0.0;
        for (std::size_t i = 0; i < views[v].ids.size(); ++i) {
            if (!pb.inlier[v][i]) {
                ++vr.outliers;
                continue;
            }
            Eigen::Vector2d uv;
            project(res.camera, s.R[v], s.t[v], pb.target.points_mm[static_cast<std::size_t>(views[v].ids[i])], uv,
                    nullptr, nullptr);
            sum += (uv - views[v].points_px[i]).squaredNorm();
            ++vr.points;
        }
        vr.rms_px = vr.points ? std::sqrt(sum / vr.points) : 0.0;
        res.outliers += vr.outliers;
        res.views.push_back(vr);
    }
}

// The free intrinsics' standard deviations from the reduced normal equations (NaN where
// there are no degrees of freedom left).
void parameter_stddevs(const Problem& pb, const State& s, const std::vector<int>& free, int n, double ssr,
                       CalibrationResult& res) {
    res.stddev.fill(kNaN);
    const int dof = 2 * n - static_cast<int>(free.size()) - 6 * static_cast<int>(pb.views.size());
    if (dof <= 0) return;
    Normal N;
    build_normal(pb, s, free, N);
    std::vector<Eigen::Matrix<double, 6, 6>> Vinv;
    const Eigen::MatrixXd S = schur(N, 0.0, Vinv);
    const Eigen::MatrixXd cov = S.fullPivLu().inverse() * (ssr / dof);
    for (std::size_t f = 0; f < free.size(); ++f)
        res.stddev[static_cast<std::size_t>(free[f])] =
            std::sqrt(std::max(0.0, cov(static_cast<Eigen::Index>(f), static_cast<Eigen::Index>(f))));
}

}  // namespace

Result<CalibrationResult> calibrate_camera(const std::vector<CalibrationView>& views_in, const GridTarget& target,
                                           int width, int height, const CalibrationOptions& opt,
                                           const CameraModel* initial) {
    Result<std::vector<CalibrationView>> usable = usable_views(views_in, target, opt);
    if (!usable) return usable.error();
    const std::vector<CalibrationView> views = std::move(*usable);
    Problem pb{views, target, width, height, {}};
    for (const auto& v : views) pb.inlier.emplace_back(v.ids.size(), 1);

    CalibrationResult res;
    State s;
    Result<std::string> how = initial_intrinsics(views, target, width, height, opt, initial, s.k);
    if (!how) return how.error();
    res.initialisation = *how;
    const CameraModel start = camera_of(s.k, width, height);
    for (const auto& v : views) {
        Eigen::Matrix3d R;
        Eigen::Vector3d t;
        if (!pose_from_points(start, v, target, R, t)) return make_error(v.name + ": no pose from its homography");
        s.R.push_back(R);
        s.t.push_back(t);
    }

    std::vector<int> free = {kFx, kFy, kCx, kCy, kK1, kK2};
    if (opt.tangential) free.insert(free.end(), {kP1, kP2});
    if (opt.k3) free.push_back(kK3);
    res.free.fill(false);
    for (int f : free) res.free[static_cast<std::size_t>(f)] = true;

    // Poses alone first (each view on its own), then everything.
    res.iterations = levenberg_marquardt(pb, s, {}, 50);
    res.iterations += fit_with_outliers(pb, s, free, opt);

    res.camera = camera_of(s.k, width, height);
    int n = 0;
    const double ssr = cost_of(pb, s, &n);
    res.points = n;
    res.rms_px = n > 0 ? std::sqrt(ssr / n) : 0.0;
    report_views(pb, s, res);
    parameter_stddevs(pb, s, free, n, ssr, res);
    coverage_warnings(pb, res, opt);
    return res;
}

}  // namespace teleaid
