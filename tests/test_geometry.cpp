// Unit tests of the geometry layer: camera model (docs/DESIGN.md "Lens"), rotations and
// transforms, and the pose error against a goal (docs/DESIGN.md "Pose error", paper Appendix 1).
// Expected values are derived independently in the tests (formulas written out from docs/DESIGN.md,
// explicit rotation matrices, a world model of target, tool and camera), never copied from the
// code's output.

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/homography.hpp"
#include "teleaid/geometry/pose_error.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"

namespace teleaid {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// The plumb_bob model exactly as docs/DESIGN.md "Lens" writes it.
Eigen::Vector2d design_distort(const std::array<double, 5>& d, const Eigen::Vector2d& p) {
    const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double r4 = r2 * r2, r6 = r4 * r2;
    const double radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    return {xd, yd};
}

CameraModel all_coefficients_camera() {
    CameraModel cam;
    cam.fx = 583.25;
    cam.fy = 579.5;
    cam.cx = 321.75;
    cam.cy = 238.25;
    cam.distortion = {-0.23, 0.071, 0.0017, -0.0023, 0.012};
    return cam;
}

CameraModel barrel_camera(double p1 = 0.0, double p2 = 0.0) {
    CameraModel cam;  // 640×480, fx = fy = 580, cx = 319.5, cy = 239.5
    cam.distortion = {-0.25, 0.08, p1, p2, 0.0};
    return cam;
}

Eigen::Matrix3d Rx(double a) {
    Eigen::Matrix3d R;
    R << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    return R;
}
Eigen::Matrix3d Ry(double a) {
    Eigen::Matrix3d R;
    R << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
    return R;
}
Eigen::Matrix3d Rz(double a) {
    Eigen::Matrix3d R;
    R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    return R;
}

// Rodrigues' formula written out: R = I + sin θ K + (1 − cos θ) K².
Eigen::Matrix3d rodrigues(const Eigen::Vector3d& rvec) {
    const double th = rvec.norm();
    const Eigen::Vector3d k = rvec / th;
    Eigen::Matrix3d K;
    K << 0, -k.z(), k.y(), k.z(), 0, -k.x(), -k.y(), k.x(), 0;
    return Eigen::Matrix3d::Identity() + std::sin(th) * K + (1.0 - std::cos(th)) * K * K;
}

Eigen::Matrix3d random_rotation(std::mt19937& rng, double max_angle = kPi) {
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> a(0.0, max_angle);
    Eigen::Vector3d axis(n(rng), n(rng), n(rng));
    axis.normalize();
    return Eigen::AngleAxisd(a(rng), axis).toRotationMatrix();
}

Transform random_transform(std::mt19937& rng, double max_translation = 300.0) {
    std::uniform_real_distribution<double> u(-max_translation, max_translation);
    return make_transform(random_rotation(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
}

double max_abs_diff(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) { return (a - b).cwiseAbs().maxCoeff(); }

// ---------------------------------------------------------------------------------------------
// Camera model

TEST(CameraModel, DistortMatchesDesignFormulaWithAllCoefficients) {
    const CameraModel cam = all_coefficients_camera();
    std::mt19937 rng(1234);
    std::uniform_real_distribution<double> u(-0.7, 0.7);
    for (int i = 0; i < 2000; ++i) {
        const Eigen::Vector2d p(u(rng), u(rng));
        const Eigen::Vector2d expected = design_distort(cam.distortion, p);
        const Eigen::Vector2d got = cam.distort_normalized(p);
        EXPECT_NEAR(got.x(), expected.x(), 1e-14) << p.transpose();
        EXPECT_NEAR(got.y(), expected.y(), 1e-14) << p.transpose();
        Eigen::Matrix2d J;
        const Eigen::Vector2d got_j = cam.distort_normalized(p, J);
        EXPECT_NEAR(got_j.x(), expected.x(), 1e-14);
        EXPECT_NEAR(got_j.y(), expected.y(), 1e-14);
    }
}

TEST(CameraModel, EachCoefficientActsWhereTheFormulaSays) {
    // One coefficient at a time at a point chosen so that each term is distinguishable.
    const Eigen::Vector2d p(0.3, -0.2);
    const double r2 = 0.13;
    for (int k = 0; k < 5; ++k) {
        CameraModel cam;
        cam.distortion = {};
        cam.distortion[k] = 0.1;
        Eigen::Vector2d e = p;
        switch (k) {
            case 0: e = p * (1.0 + 0.1 * r2); break;
            case 1: e = p * (1.0 + 0.1 * r2 * r2); break;
            case 2: e = p + Eigen::Vector2d(2.0 * 0.1 * p.x() * p.y(), 0.1 * (r2 + 2.0 * p.y() * p.y())); break;
            case 3: e = p + Eigen::Vector2d(0.1 * (r2 + 2.0 * p.x() * p.x()), 2.0 * 0.1 * p.x() * p.y()); break;
            case 4: e = p * (1.0 + 0.1 * r2 * r2 * r2); break;
        }
        const Eigen::Vector2d got = cam.distort_normalized(p);
        EXPECT_NEAR(got.x(), e.x(), 1e-15) << "coefficient " << k;
        EXPECT_NEAR(got.y(), e.y(), 1e-15) << "coefficient " << k;
        EXPECT_TRUE(cam.has_distortion());
    }
    CameraModel none;
    none.distortion = {};
    EXPECT_FALSE(none.has_distortion());
    EXPECT_EQ(none.distort_normalized(p), p);
}

TEST(CameraModel, JacobianMatchesCentralDifferences) {
    const CameraModel cam = all_coefficients_camera();
    std::mt19937 rng(99);
    std::uniform_real_distribution<double> u(-0.7, 0.7);
    const double h = 1e-6;
    for (int i = 0; i < 500; ++i) {
        const Eigen::Vector2d p(u(rng), u(rng));
        Eigen::Matrix2d J;
        cam.distort_normalized(p, J);
        Eigen::Matrix2d Jn;
        for (int c = 0; c < 2; ++c) {
            Eigen::Vector2d dp = Eigen::Vector2d::Zero();
            dp(c) = h;
            Jn.col(c) = (design_distort(cam.distortion, p + dp) - design_distort(cam.distortion, p - dp)) / (2.0 * h);
        }
        EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-8) << "at " << p.transpose() << "\nJ=\n" << J << "\nJn=\n" << Jn;
    }
}

// Distorted pixel → normalized → pixel, for every pixel of the image, and normalized →
// distorted → normalized for the same field of view; errors in pixels (fx = 580).
void check_round_trip_whole_image(const CameraModel& cam) {
    double worst_px = 0.0, worst_norm_px = 0.0;
    int failures = 0;
    for (int v = 0; v < cam.height; ++v) {
        for (int u = 0; u < cam.width; ++u) {
            const Eigen::Vector2d uv(u, v);
            Eigen::Vector2d xy;
            if (!cam.normalized_from_pixel(uv, xy)) {
                ++failures;
                continue;
            }
            worst_px = std::max(worst_px, (cam.pixel_from_normalized(xy) - uv).norm());
            // undistort ∘ distort from an undistorted point: perturb off the grid so the point
            // is not the one just computed.
            const Eigen::Vector2d x0 = xy + Eigen::Vector2d(0.3 / cam.fx, -0.2 / cam.fy);
            const Eigen::Vector2d xd = design_distort(cam.distortion, x0);
            Eigen::Vector2d back;
            if (!cam.undistort_normalized(xd, back)) {
                ++failures;
                continue;
            }
            worst_norm_px =
                std::max(worst_norm_px, std::hypot(cam.fx * (back.x() - x0.x()), cam.fy * (back.y() - x0.y())));
        }
    }
    EXPECT_EQ(failures, 0);
    EXPECT_LT(worst_px, 1e-4);
    EXPECT_LT(worst_norm_px, 1e-4);
}

TEST(CameraModel, UndistortDistortRoundTripOverWholeImageRadial) { check_round_trip_whole_image(barrel_camera()); }

TEST(CameraModel, UndistortDistortRoundTripOverWholeImageTangential) {
    check_round_trip_whole_image(barrel_camera(0.0021, -0.0016));
}

TEST(CameraModel, UndistortActuallyUndoesTheDistortion) {
    // A corner pixel under barrel distortion must move outwards when undistorted: r_u > r_d.
    const CameraModel cam = barrel_camera();
    Eigen::Vector2d xy;
    ASSERT_TRUE(cam.normalized_from_pixel(Eigen::Vector2d(0.0, 0.0), xy));
    const Eigen::Vector2d xd((0.0 - cam.cx) / cam.fx, (0.0 - cam.cy) / cam.fy);
    EXPECT_GT(xy.norm(), xd.norm() * 1.05);
    // Same direction (purely radial lens).
    EXPECT_NEAR(xy.x() * xd.y() - xy.y() * xd.x(), 0.0, 1e-12);
    // And r_u solves r_d = r_u (1 + k1 r_u² + k2 r_u⁴).
    const double ru = xy.norm();
    EXPECT_NEAR(ru * (1.0 - 0.25 * ru * ru + 0.08 * std::pow(ru, 4)), xd.norm(), 1e-12);
}

TEST(CameraModel, UndistortFromNearbyGuessGivesSameAnswer) {
    const CameraModel cam = barrel_camera(0.0012, -0.0009);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uu(0.0, 639.0), vv(0.0, 479.0), small(-2e-3, 2e-3);
    for (int i = 0; i < 1000; ++i) {
        const Eigen::Vector2d xd((uu(rng) - cam.cx) / cam.fx, (vv(rng) - cam.cy) / cam.fy);
        Eigen::Vector2d plain, from_guess;
        ASSERT_TRUE(cam.undistort_normalized(xd, plain));
        const Eigen::Vector2d guess = plain + Eigen::Vector2d(small(rng), small(rng));
        ASSERT_TRUE(cam.undistort_normalized_from(xd, guess, from_guess));
        EXPECT_LT((plain - from_guess).norm() * cam.fx, 1e-8);
        EXPECT_LT((design_distort(cam.distortion, from_guess) - xd).norm(), 1e-12);
    }
}

TEST(CameraModel, UndistortWithoutDistortionIsIdentity) {
    CameraModel cam;
    cam.distortion = {};
    Eigen::Vector2d xy;
    ASSERT_TRUE(cam.undistort_normalized(Eigen::Vector2d(0.4, -0.3), xy));
    EXPECT_EQ(xy, Eigen::Vector2d(0.4, -0.3));
}

TEST(CameraModel, ProjectEqualsFormula) {
    const CameraModel cam = all_coefficients_camera();
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> xy(-400.0, 400.0), z(200.0, 2000.0);
    for (int i = 0; i < 500; ++i) {
        const Eigen::Vector3d P(xy(rng), xy(rng), z(rng));
        const Eigen::Vector2d n(P.x() / P.z(), P.y() / P.z());
        if (n.norm() > 0.8) continue;
        const Eigen::Vector2d d = design_distort(cam.distortion, n);
        const Eigen::Vector2d expected(cam.fx * d.x() + cam.cx, cam.fy * d.y() + cam.cy);
        const Eigen::Vector2d got = cam.project(P);
        EXPECT_NEAR(got.x(), expected.x(), 1e-10);
        EXPECT_NEAR(got.y(), expected.y(), 1e-10);
        // The projection does not depend on the point's depth along its ray.
        const Eigen::Vector2d got2 = cam.project(P * 3.5);
        EXPECT_NEAR(got2.x(), expected.x(), 1e-10);
        EXPECT_NEAR(got2.y(), expected.y(), 1e-10);
    }
}

TEST(CameraModel, PixelCentreConventionAndAxes) {
    CameraModel cam = barrel_camera(0.002, -0.001);
    // On the optical axis: exactly the principal point, whatever the distortion.
    const Eigen::Vector2d c = cam.project(Eigen::Vector3d(0.0, 0.0, 750.0));
    EXPECT_DOUBLE_EQ(c.x(), 319.5);
    EXPECT_DOUBLE_EQ(c.y(), 239.5);
    // 319.5 = (640 − 1) / 2: the optical axis through the middle of a 640×480 image whose top-left
    // pixel centre is (0, 0).
    EXPECT_DOUBLE_EQ(cam.cx, (cam.width - 1) / 2.0);
    EXPECT_DOUBLE_EQ(cam.cy, (cam.height - 1) / 2.0);
    Eigen::Vector2d xy;
    ASSERT_TRUE(cam.normalized_from_pixel(Eigen::Vector2d(319.5, 239.5), xy));
    EXPECT_NEAR(xy.norm(), 0.0, 1e-15);
    // x right, y down: a point right of and below the axis lands right of and below (cx, cy).
    const Eigen::Vector2d rd = cam.project(Eigen::Vector3d(50.0, 30.0, 500.0));
    EXPECT_GT(rd.x(), 319.5);
    EXPECT_GT(rd.y(), 239.5);
    // Without distortion, one focal length per unit of X/Z.
    cam.distortion = {};
    const Eigen::Vector2d one = cam.project(Eigen::Vector3d(1.0, -2.0, 580.0));
    EXPECT_NEAR(one.x(), 320.5, 1e-12);
    EXPECT_NEAR(one.y(), 237.5, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Transforms

TEST(Transform, PitchYawRollIsRzRyRx) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> a(-kPi, kPi);
    for (int i = 0; i < 200; ++i) {
        const PitchYawRoll pyr{a(rng), a(rng), a(rng)};
        const Eigen::Matrix3d expected = Rz(pyr.roll) * Ry(pyr.yaw) * Rx(pyr.pitch);
        EXPECT_LT((rotation_from_pitch_yaw_roll(pyr) - expected).cwiseAbs().maxCoeff(), 1e-14);
    }
    // Each angle alone rotates about its own axis: pitch about x keeps x fixed, etc.
    const Eigen::Matrix3d Rp = rotation_from_pitch_yaw_roll({0.3, 0.0, 0.0});
    EXPECT_LT((Rp * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX()).norm(), 1e-15);
    EXPECT_NEAR((Rp * Eigen::Vector3d::UnitY()).z(), std::sin(0.3), 1e-15);  // right-handed
    const Eigen::Matrix3d Rw = rotation_from_pitch_yaw_roll({0.0, 0.3, 0.0});
    EXPECT_LT((Rw * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
    EXPECT_NEAR((Rw * Eigen::Vector3d::UnitZ()).x(), std::sin(0.3), 1e-15);
    const Eigen::Matrix3d Rr = rotation_from_pitch_yaw_roll({0.0, 0.0, 0.3});
    EXPECT_LT((Rr * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
    EXPECT_NEAR((Rr * Eigen::Vector3d::UnitX()).y(), std::sin(0.3), 1e-15);
}

TEST(Transform, PitchYawRollInverse) {
    std::mt19937 rng(12);
    std::uniform_real_distribution<double> a(-kPi + 1e-3, kPi - 1e-3), b(-89.0 * kDeg, 89.0 * kDeg);
    for (int i = 0; i < 1000; ++i) {
        const PitchYawRoll pyr{a(rng), b(rng), a(rng)};
        const Eigen::Matrix3d R = Rz(pyr.roll) * Ry(pyr.yaw) * Rx(pyr.pitch);
        const PitchYawRoll back = pitch_yaw_roll_from_rotation(R);
        EXPECT_NEAR(back.pitch, pyr.pitch, 1e-10);
        EXPECT_NEAR(back.yaw, pyr.yaw, 1e-10);
        EXPECT_NEAR(back.roll, pyr.roll, 1e-10);
    }
}

TEST(Transform, PitchYawRollAtGimbalLockStillReproducesRotation) {
    for (double yaw : {90.0 * kDeg, -90.0 * kDeg}) {
        const Eigen::Matrix3d R = Rz(0.4) * Ry(yaw) * Rx(-0.7);
        const PitchYawRoll back = pitch_yaw_roll_from_rotation(R);
        EXPECT_EQ(back.roll, 0.0);
        EXPECT_NEAR(back.yaw, yaw, 1e-7);
        EXPECT_LT((Rz(back.roll) * Ry(back.yaw) * Rx(back.pitch) - R).cwiseAbs().maxCoeff(), 1e-7);
    }
}

TEST(Transform, RotationVectorRoundTripAndRodrigues) {
    std::mt19937 rng(13);
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> ang(1e-6, kPi - 1e-3);
    for (int i = 0; i < 500; ++i) {
        const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
        const Eigen::Vector3d rvec = axis * ang(rng);
        const Eigen::Matrix3d R = rotation_from_vector(rvec);
        EXPECT_LT((R - rodrigues(rvec)).cwiseAbs().maxCoeff(), 1e-14);
        EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
        EXPECT_LT((vector_from_rotation(R) - rvec).norm(), 1e-10 * std::max(1.0, rvec.norm()));
        // The rotation vector's axis is fixed by the rotation.
        EXPECT_LT((R * axis - axis).norm(), 1e-14);
    }
    EXPECT_EQ(rotation_from_vector(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity());
    EXPECT_LT(vector_from_rotation(Eigen::Matrix3d::Identity()).norm(), 1e-15);
    const Eigen::Vector3d tiny(3e-9, -1e-9, 2e-9);
    EXPECT_LT((vector_from_rotation(rotation_from_vector(tiny)) - tiny).norm(), 1e-15);
}

TEST(Transform, RotationAngleBetween) {
    std::mt19937 rng(14);
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> ang(1e-3, kPi - 1e-3);
    for (int i = 0; i < 500; ++i) {
        const Eigen::Matrix3d A = random_rotation(rng);
        const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
        const double th = ang(rng);
        const Eigen::Matrix3d Q = Eigen::AngleAxisd(th, axis).toRotationMatrix();
        EXPECT_NEAR(rotation_angle_between(A, A * Q), th, 1e-9);
        EXPECT_NEAR(rotation_angle_between(A * Q, A), th, 1e-9);  // symmetric
        EXPECT_NEAR(rotation_angle_between(A, Q * A), th, 1e-9);  // either side
    }
    const Eigen::Matrix3d A = random_rotation(rng);
    EXPECT_NEAR(rotation_angle_between(A, A), 0.0, 1e-7);
    EXPECT_NEAR(rotation_angle_between(Eigen::Matrix3d::Identity(), Rz(kPi)), kPi, 1e-12);
}

TEST(Transform, RotationAngleBetweenSmallAngles) {
    // rotation_angle_between once took acos((tr(AᵀB) − 1) / 2),
    // which cannot resolve angles below ~1.5e-8 rad: cos θ = 1 − θ²/2 rounds to 1 (→ 0) or to the
    // next double below 1 (→ 1.49e-8, 2.1e-8, 2.98e-8, ...). Sub-1e-7 rad pose differences are
    // misreported (e.g. a 1e-9 rad difference read 0; 1e-8 read 0 or 1.5e-8).
    // θ = atan2(‖vee(M − Mᵀ)‖ / 2, (tr M − 1) / 2) with M = AᵀB is accurate at every angle.
    std::mt19937 rng(15);
    for (double th : {3e-7, 1e-8, 3e-9, 1e-10}) {
        const Eigen::Matrix3d A = random_rotation(rng);
        const Eigen::Matrix3d B = A * Eigen::AngleAxisd(th, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
        EXPECT_NEAR(rotation_angle_between(A, B), th, 0.01 * th) << "angle " << th;
    }
}

TEST(Transform, MakeTransformMapsPoints) {
    const Eigen::Matrix3d R = Rz(0.5) * Rx(0.2);
    const Eigen::Vector3d t(10.0, -4.0, 250.0);
    const Transform T = make_transform(R, t);
    const Eigen::Vector3d p(1.0, 2.0, 3.0);
    EXPECT_LT((T * p - (R * p + t)).norm(), 1e-12);
    EXPECT_LT((T.inverse() * (T * p) - p).norm(), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Pose error
//
// World model: {W} world, {S} the target fixed in the world (T_W_S), the tool now {T'} (T_W_now)
// and at the goal {T} (T_W_goal), the camera rigidly mounted on the tool (T_tool_camera). The
// vision system sees T_camera_target = (T_W_tool · T_tool_camera)⁻¹ · T_W_S.

struct World {
    Transform T_W_S;
    Transform T_W_now;
    Transform T_W_goal;
    Transform T_tool_camera;

    Transform camera_target_now() const { return (T_W_now * T_tool_camera).inverse() * T_W_S; }
    Transform camera_target_goal() const { return (T_W_goal * T_tool_camera).inverse() * T_W_S; }
    // The motion to make, expressed in the current tool frame: goal-tool coords → now-tool coords.
    Transform now_tool_from_goal_tool() const { return T_W_now.inverse() * T_W_goal; }
};

Transform non_trivial_mount() {
    // Camera 40 mm ahead of and 60 mm beside the tool tip, looking down 25° and rolled 90°.
    return make_transform(Rz(kPi / 2) * Rx(-25.0 * kDeg), Eigen::Vector3d(60.0, -15.0, 40.0));
}

TEST(PoseError, IdentityWhenAtGoal) {
    std::mt19937 rng(21);
    for (int i = 0; i < 20; ++i) {
        const Transform C = random_transform(rng);
        for (const Transform& X : {Transform(Transform::Identity()), non_trivial_mount()}) {
            for (PoseErrorMode mode : {PoseErrorMode::exact, PoseErrorMode::paper}) {
                const PoseError e = compute_pose_error(C, C, X, mode);
                EXPECT_LT(max_abs_diff(e.T_tool_goaltool.matrix(), Eigen::Matrix4d::Identity()), 1e-12);
                EXPECT_LT(e.translation_mm.norm(), 1e-12);
                EXPECT_NEAR(e.rotation.pitch, 0.0, 1e-12);
                EXPECT_NEAR(e.rotation.yaw, 0.0, 1e-12);
                EXPECT_NEAR(e.rotation.roll, 0.0, 1e-12);
            }
        }
    }
}

TEST(PoseError, ExactModeEqualsDesignFormula) {
    std::mt19937 rng(22);
    for (int i = 0; i < 200; ++i) {
        const Transform now = random_transform(rng), goal = random_transform(rng), X = random_transform(rng, 100.0);
        const Eigen::Matrix4d expected = X.matrix() * now.matrix() * goal.matrix().inverse() * X.matrix().inverse();
        const PoseError e = compute_pose_error(now, goal, X, PoseErrorMode::exact);
        EXPECT_LT(max_abs_diff(e.T_tool_goaltool.matrix(), expected), 1e-9);
        EXPECT_LT((e.translation_mm - expected.topRightCorner<3, 1>()).norm(), 1e-9);
        // The reported angles describe the reported rotation (R = Rz(roll) Ry(yaw) Rx(pitch)).
        const Eigen::Matrix3d R = Rz(e.rotation.roll) * Ry(e.rotation.yaw) * Rx(e.rotation.pitch);
        EXPECT_LT((R - expected.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-9);
    }
}

TEST(PoseError, PaperModeEqualsGoalInverseTimesNow) {
    std::mt19937 rng(23);
    for (int i = 0; i < 200; ++i) {
        const Transform now = random_transform(rng), goal = random_transform(rng), X = random_transform(rng, 100.0);
        const Eigen::Matrix4d expected = goal.matrix().inverse() * now.matrix();
        const PoseError e = compute_pose_error(now, goal, X, PoseErrorMode::paper);
        EXPECT_LT(max_abs_diff(e.T_tool_goaltool.matrix(), expected), 1e-9);
        EXPECT_LT((e.translation_mm - expected.topRightCorner<3, 1>()).norm(), 1e-9);
    }
}

TEST(PoseError, PureToolTranslationWithNonTrivialMount) {
    // The tool must move by d (in the current tool frame), no rotation.
    World w;
    w.T_W_S = make_transform(Rz(0.3) * Ry(2.6), Eigen::Vector3d(500.0, 200.0, 100.0));
    w.T_W_now = make_transform(Rx(0.4) * Rz(-1.1), Eigen::Vector3d(120.0, -80.0, 300.0));
    const Eigen::Vector3d d(35.0, -12.0, 80.0);
    w.T_W_goal = w.T_W_now * make_transform(Eigen::Matrix3d::Identity(), d);
    w.T_tool_camera = non_trivial_mount();

    const PoseError e =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::exact);
    EXPECT_LT((e.T_tool_goaltool.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((e.translation_mm - d).norm(), 1e-9);
    EXPECT_NEAR(e.rotation.pitch, 0.0, 1e-12);
    EXPECT_NEAR(e.rotation.yaw, 0.0, 1e-12);
    EXPECT_NEAR(e.rotation.roll, 0.0, 1e-12);
    // The goal tool origin, mapped into the current tool frame, is at d.
    EXPECT_LT((e.T_tool_goaltool * Eigen::Vector3d::Zero() - d).norm(), 1e-9);
}

TEST(PoseError, ExactModeIsToolNowInverseTimesToolGoalForAnyMotion) {
    std::mt19937 rng(24);
    for (int i = 0; i < 100; ++i) {
        World w;
        w.T_W_S = random_transform(rng, 1000.0);
        w.T_W_now = random_transform(rng, 1000.0);
        std::uniform_real_distribution<double> u(-100.0, 100.0);
        const Eigen::Matrix3d Rd = random_rotation(rng, 1.2);
        const Eigen::Vector3d d(u(rng), u(rng), u(rng));
        w.T_W_goal = w.T_W_now * make_transform(Rd, d);
        w.T_tool_camera = random_transform(rng, 80.0);
        const PoseError e =
            compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::exact);
        EXPECT_LT((e.T_tool_goaltool.linear() - Rd).cwiseAbs().maxCoeff(), 1e-9);
        EXPECT_LT((e.translation_mm - d).norm(), 1e-7);
        const PitchYawRoll expected = pitch_yaw_roll_from_rotation(Rd);
        EXPECT_NEAR(e.rotation.pitch, expected.pitch, 1e-8);
        EXPECT_NEAR(e.rotation.yaw, expected.yaw, 1e-8);
        EXPECT_NEAR(e.rotation.roll, expected.roll, 1e-8);
        // Mapping: a point fixed to the goal tool, in current tool coordinates.
        const Eigen::Vector3d q(5.0, -7.0, 11.0);
        EXPECT_LT((e.T_tool_goaltool * q - w.T_W_now.inverse() * (w.T_W_goal * q)).norm(), 1e-7);
    }
}

TEST(PoseError, PaperTranslationDiffersWithRotationAndNonTrivialMount) {
    // A recorded goal with the target seen head-on (the usual way of recording it) and a camera
    // mounted at an angle; the operator is off by a rotation of 15° and a translation.
    World w;
    w.T_tool_camera = non_trivial_mount();
    w.T_W_goal = make_transform(Rz(0.2), Eigen::Vector3d(0.0, 0.0, 0.0));
    // Target 400 mm straight ahead of the goal camera, head-on and upright (R_camera_target = I).
    const Transform T_camera_target_goal = make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 400));
    w.T_W_S = w.T_W_goal * w.T_tool_camera * T_camera_target_goal;
    const Eigen::Matrix3d Rd = (Rx(10.0 * kDeg) * Ry(-8.0 * kDeg) * Rz(6.0 * kDeg));
    const Eigen::Vector3d d(20.0, -30.0, 50.0);
    w.T_W_now = w.T_W_goal * make_transform(Rd, d).inverse();  // so that now⁻¹·goal = (Rd, d)
    ASSERT_LT((w.now_tool_from_goal_tool().matrix() - make_transform(Rd, d).matrix()).cwiseAbs().maxCoeff(), 1e-9);

    const PoseError exact =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::exact);
    const PoseError paper =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::paper);
    EXPECT_LT((exact.translation_mm - d).norm(), 1e-9);
    EXPECT_GT((paper.translation_mm - exact.translation_mm).norm(), 10.0);
    // Both describe a rotation of the same size (the paper's is the same rotation seen from the
    // target's axes), so only the translation carries the extra term.
    EXPECT_NEAR(rotation_angle_between(Eigen::Matrix3d::Identity(), paper.T_tool_goaltool.linear()),
                rotation_angle_between(Eigen::Matrix3d::Identity(), Rd), 1e-9);
    // Paper Appendix 1: [T_C_S(goal)]⁻¹ · T_C'_S(now) = T_S_goaltool · T_nowtool_S, whatever the mount.
    const Transform appendix = w.T_W_S.inverse() * w.T_W_goal * w.T_W_now.inverse() * w.T_W_S;
    EXPECT_LT(max_abs_diff(paper.T_tool_goaltool.matrix(), appendix.matrix()), 1e-9);
}

TEST(PoseError, PaperTranslationCoincidesWithoutRotationAndIdentityMount) {
    // The paper's situation: no rotation between the tool now and at the goal, the camera frame
    // is the tool frame, and the goal recorded with the target seen head-on (so the target's axes
    // are parallel to the goal tool's, the paper's "special relationship").
    World w;
    w.T_tool_camera = Transform::Identity();
    w.T_W_goal = make_transform(Ry(0.7) * Rz(-0.4), Eigen::Vector3d(100.0, 50.0, -30.0));
    w.T_W_S = w.T_W_goal * make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(12.0, -7.0, 350.0));
    const Eigen::Vector3d d(-25.0, 40.0, 90.0);
    w.T_W_now = w.T_W_goal * make_transform(Eigen::Matrix3d::Identity(), -d);
    const PoseError exact =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::exact);
    const PoseError paper =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::paper);
    EXPECT_LT((exact.translation_mm - d).norm(), 1e-9);
    EXPECT_LT((paper.translation_mm - exact.translation_mm).norm(), 1e-9);
    EXPECT_LT(max_abs_diff(paper.T_tool_goaltool.matrix(), exact.T_tool_goaltool.matrix()), 1e-9);

    // Same motion with a rotation added: the paper's translation picks up the extra term.
    w.T_W_now = w.T_W_goal * make_transform(Rx(0.2) * Rz(0.15), -d);
    const PoseError exact_r =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::exact);
    const PoseError paper_r =
        compute_pose_error(w.camera_target_now(), w.camera_target_goal(), w.T_tool_camera, PoseErrorMode::paper);
    EXPECT_GT((paper_r.translation_mm - exact_r.translation_mm).norm(), 10.0);
    // ...while its rotation is right in this configuration (paper §3.1: "we were able to compute R").
    EXPECT_LT((paper_r.T_tool_goaltool.linear() - exact_r.T_tool_goaltool.linear()).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Homography, FourPointsGiveTheProjectiveMapThroughThemAndBeyond) {
    Eigen::Matrix3d truth;
    truth << 1.7, 0.2, 320.0, -0.15, 1.6, 240.0, 4e-4, -3e-4, 1.0;
    const std::array<Eigen::Vector2d, 4> src{Eigen::Vector2d(-82.5, -31.5), Eigen::Vector2d(82.5, -31.5),
                                             Eigen::Vector2d(82.5, 31.5), Eigen::Vector2d(-82.5, 31.5)};
    std::array<Eigen::Vector2d, 4> dst;
    for (int i = 0; i < 4; ++i) dst[i] = apply_homography(truth, src[i]);
    Eigen::Matrix3d H;
    ASSERT_TRUE(homography_4pt(src, dst, H));
    EXPECT_NEAR((H - truth).norm(), 0.0, 1e-9 * truth.norm());
    for (int i = 0; i < 4; ++i) EXPECT_NEAR((apply_homography(H, src[i]) - dst[i]).norm(), 0.0, 1e-9);
    // A fifth point (the target's P5) goes where the true map takes it.
    const Eigen::Vector2d p5(0.0, -31.5);
    EXPECT_NEAR((apply_homography(H, p5) - apply_homography(truth, p5)).norm(), 0.0, 1e-9);
}

TEST(Homography, FourPointsThatDetermineNoMapAreRefused) {
    const std::array<Eigen::Vector2d, 4> square{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0), Eigen::Vector2d(1, 1),
                                                Eigen::Vector2d(0, 1)};
    Eigen::Matrix3d H;
    // Three model points on one line.
    const std::array<Eigen::Vector2d, 4> collinear{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0), Eigen::Vector2d(2, 0),
                                                   Eigen::Vector2d(0, 1)};
    EXPECT_FALSE(homography_4pt(collinear, square, H));
    // A repeated model point.
    const std::array<Eigen::Vector2d, 4> repeated{Eigen::Vector2d(0, 0), Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1),
                                                  Eigen::Vector2d(0, 1)};
    EXPECT_FALSE(homography_4pt(repeated, square, H));
    EXPECT_TRUE(homography_4pt(square, square, H));
    EXPECT_NEAR((H - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
}

TEST(TargetModelRings, RadiiRatiosAndAreaFollowTheDiameters) {
    TargetModel t;  // the paper's rings: 20 mm outer, 10 mm inner
    EXPECT_DOUBLE_EQ(t.ring_outer_radius_mm(), 10.0);
    EXPECT_DOUBLE_EQ(t.ring_inner_radius_mm(), 5.0);
    EXPECT_DOUBLE_EQ(t.ring_inner_over_outer(), 0.5);
    EXPECT_DOUBLE_EQ(t.ring_ratio_sq(), 4.0);
    EXPECT_DOUBLE_EQ(t.ring_outer_area_mm2(), 100.0 * std::numbers::pi);
    t.ring_outer_diameter_mm = 30.0;
    t.ring_inner_diameter_mm = 12.0;
    EXPECT_DOUBLE_EQ(t.ring_outer_radius_mm(), 15.0);
    EXPECT_DOUBLE_EQ(t.ring_inner_over_outer(), 0.4);
    EXPECT_NEAR(t.ring_ratio_sq(), 6.25, 1e-12);
    EXPECT_NEAR(t.ring_outer_area_mm2(), 225.0 * std::numbers::pi, 1e-9);
}

}  // namespace
}  // namespace teleaid
