// Direct least-squares ellipse fit (Fitzgibbon, Pilu & Fisher 1999, in the numerically stable
// form of Halíř & Flusser 1998) and the centre of two concentric circles from their images.
#pragma once

#include <Eigen/Core>

namespace teleaid {

// A conic xᵀ C x = 0 over homogeneous points x = (u, v, 1).
struct Conic {
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
};

struct EllipseParams {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    double semi_major = 0.0;
    double semi_minor = 0.0;
    double angle = 0.0;  // of the major axis, radians from +u
};

// Accumulates points for a fit without storing them. Points are taken relative to `origin`
// and divided by `scale` (set both to the expected centre and size) for conditioning.
class EllipseFitter {
public:
    EllipseFitter(const Eigen::Vector2d& origin, double scale) : origin_(origin), scale_(scale) {}
    void add(const Eigen::Vector2d& p) { accumulate(p, 1.0); }
    // Takes back a point added before (a robust refit drops outliers without a second pass).
    void remove(const Eigen::Vector2d& p) { accumulate(p, -1.0); }
    int count() const { return n_; }
    // Fits; false when the points do not determine an ellipse. The conic is in the fitter's
    // local coordinates (see to_local()).
    bool fit(Conic& local_conic) const;
    Eigen::Vector2d to_local(const Eigen::Vector2d& p) const { return (p - origin_) / scale_; }
    Eigen::Vector2d from_local(const Eigen::Vector2d& q) const { return q * scale_ + origin_; }
    double scale() const { return scale_; }

private:
    void accumulate(const Eigen::Vector2d& p, double weight);

    Eigen::Vector2d origin_;
    double scale_;
    Eigen::Matrix3d s1_ = Eigen::Matrix3d::Zero(), s2_ = Eigen::Matrix3d::Zero(), s3_ = Eigen::Matrix3d::Zero();
    int n_ = 0;
};

// Centre, axes and orientation of an ellipse conic; false if the conic is not an ellipse.
bool ellipse_params(const Conic& conic, EllipseParams& out);

// The image of the common centre of two concentric circles from their image conics (exact under
// perspective: the centre is the eigenvector of C_inner⁻¹ C_outer whose eigenvalue stands apart).
// `ratio_sq` is that eigenvalue over the other two's mean: (R_outer / R_inner)², a projective
// invariant. `degeneracy` is how far the other two are from equal (0 for a perfect pair).
struct ConcentricCentre {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    double ratio_sq = 0.0;
    double degeneracy = 0.0;
};
bool concentric_centre(const Conic& inner, const Conic& outer, ConcentricCentre& out);

// Signed algebraic distance scaled to roughly pixels: ≈ distance of p to the ellipse.
double conic_distance(const Conic& conic, const Eigen::Vector2d& p);

}  // namespace teleaid
