#include "teleaid/sim/scene_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include <Eigen/Geometry>

#include "teleaid/image/yuv.hpp"

namespace teleaid {
namespace {

constexpr double kNearMm = 10.0;
constexpr int kDiscSides = 20;
constexpr double kCardMarginMm = 18.0;  // as the wrist camera's card (SceneParams::card_margin_mm)

struct Ycc {
    std::uint8_t y, cb, cr;
};

// Full-range BT.601 (the inverse of yuv.hpp's rgb_from_ycbcr).
Ycc ycc_from_rgb(Rgb c) {
    const double r = c.r, g = c.g, b = c.b;
    const auto clamp = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
    return Ycc{clamp(0.299 * r + 0.587 * g + 0.114 * b), clamp(128.0 - 0.168736 * r - 0.331264 * g + 0.5 * b),
               clamp(128.0 + 0.5 * r - 0.418688 * g - 0.081312 * b)};
}

// A camera at `eye` looking at `at`, image up near `up` (all in the target's frame): T_scene_target.
Transform look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& at, const Eigen::Vector3d& up) {
    const Eigen::Vector3d z = (at - eye).normalized();
    const Eigen::Vector3d x = (-up).cross(z).normalized();  // image right: y × z, image y pointing down
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R_target_scene;
    R_target_scene.col(0) = x;
    R_target_scene.col(1) = y;
    R_target_scene.col(2) = z;
    return make_transform(R_target_scene, eye).inverse();
}

// Fills a convex polygon (px, any winding) in one plane at `scale` (1: luma, 0.5: chroma).
void fill_plane(std::uint8_t* plane, int w, int h, const std::vector<Eigen::Vector2d>& pts, double scale,
                std::uint8_t value, std::vector<double>& xs) {
    double ymin = 1e30, ymax = -1e30;
    for (const auto& p : pts) {
        ymin = std::min(ymin, p.y() * scale);
        ymax = std::max(ymax, p.y() * scale);
    }
    const int y0 = std::max(0, static_cast<int>(std::ceil(ymin - 0.5)));
    const int y1 = std::min(h - 1, static_cast<int>(std::floor(ymax - 0.5)));
    const std::size_t n = pts.size();
    for (int y = y0; y <= y1; ++y) {
        const double yc = y + 0.5;  // pixel centres
        xs.clear();
        for (std::size_t i = 0; i < n; ++i) {
            const Eigen::Vector2d a = pts[i] * scale, b = pts[(i + 1) % n] * scale;
            if ((a.y() <= yc) == (b.y() <= yc)) continue;
            xs.push_back(a.x() + (yc - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
        }
        if (xs.size() < 2) continue;
        const auto [lo, hi] = std::minmax_element(xs.begin(), xs.end());
        const int x0 = std::max(0, static_cast<int>(std::ceil(*lo - 0.5)));
        const int x1 = std::min(w - 1, static_cast<int>(std::floor(*hi - 0.5)));
        if (x1 >= x0)
            std::memset(plane + static_cast<std::ptrdiff_t>(y) * w + x0, value, static_cast<std::size_t>(x1 - x0 + 1));
    }
}

}  // namespace

SceneViewRenderer::SceneViewRenderer(const TargetModel& target, const SceneViewOptions& options,
                                     const Transform& T_home_camera_target)
    : target_(target), options_(options) {
    // The card's centre and the home camera's directions, in the target's frame.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : target.points_mm) centre += p;
    centre /= kTargetPoints;
    const Transform T_target_home = T_home_camera_target.inverse();
    const Eigen::Matrix3d R = T_target_home.linear();
    const Eigen::Vector3d towards_tool = (T_target_home.translation() - centre).normalized();
    const Eigen::Vector3d right = R.col(0), up = -R.col(1);
    const Eigen::Vector3d eye =
        centre + options.behind_mm * towards_tool + options.right_mm * right + options.above_mm * up;
    // Aimed between the card and the tool's home so both are in view.
    T_scene_target_ = look_at(eye, 0.5 * (centre + T_target_home.translation()), up);

    // The card, white, on a grey block behind it (the object to be handled), on a table.
    double x0 = 1e30, x1 = -1e30, y0 = 1e30, y1 = -1e30;
    for (const auto& p : target.points_mm) {
        x0 = std::min(x0, p.x());
        x1 = std::max(x1, p.x());
        y0 = std::min(y0, p.y());
        y1 = std::max(y1, p.y());
    }
    x0 -= kCardMarginMm, x1 += kCardMarginMm, y0 -= kCardMarginMm, y1 += kCardMarginMm;
    // The side of the card the tool is on: the card faces it; the block lies on the other side.
    const double facing = towards_tool.z() >= 0.0 ? 1.0 : -1.0;
    const Eigen::Vector3d block_half((x1 - x0) / 2 + 40.0, (y1 - y0) / 2 + 60.0, 90.0);
    const Eigen::Vector3d block_centre((x0 + x1) / 2, (y0 + y1) / 2, -facing * (block_half.z() + 0.5));
    faces_.clear();
    add_box(T_scene_target_, block_centre, block_half, Rgb{120, 124, 132});
    const double card_z = facing * 0.5;
    add_polygon({T_scene_target_ * Eigen::Vector3d(x0, y0, card_z), T_scene_target_ * Eigen::Vector3d(x1, y0, card_z),
                 T_scene_target_ * Eigen::Vector3d(x1, y1, card_z), T_scene_target_ * Eigen::Vector3d(x0, y1, card_z)},
                Rgb{235, 235, 228}, false);
    // Each CCC: a black disc of the ring's outer diameter, a white one of its inner diameter.
    for (const auto& p : target.points_mm)
        for (const auto& [radius, colour] : {std::pair{target.ring_outer_diameter_mm / 2, Rgb{20, 20, 20}},
                                             std::pair{target.ring_inner_diameter_mm / 2, Rgb{235, 235, 228}}}) {
            std::vector<Eigen::Vector3d> disc;
            for (int k = 0; k < kDiscSides; ++k) {
                const double a = 2.0 * std::numbers::pi * k / kDiscSides;
                disc.push_back(T_scene_target_ *
                               Eigen::Vector3d(p.x() + radius * std::cos(a), p.y() + radius * std::sin(a),
                                               card_z * (radius > target.ring_inner_diameter_mm / 2 ? 2.0 : 3.0)));
            }
            add_polygon(disc, colour, false);
        }
    static_faces_ = std::move(faces_);
    faces_.clear();
}

void SceneViewRenderer::add_polygon(const std::vector<Eigen::Vector3d>& pts, Rgb colour, bool shade) {
    Face f;
    f.points = pts;
    f.colour = colour;
    for (const auto& p : pts) f.depth += p.z();
    f.depth /= static_cast<double>(pts.size());
    if (shade && pts.size() >= 3) {
        // Lambert from a light over the scene camera's left shoulder, plus ambient.
        const Eigen::Vector3d n = (pts[1] - pts[0]).cross(pts[2] - pts[0]).normalized();
        const Eigen::Vector3d light = Eigen::Vector3d(-0.4, -0.7, -0.6).normalized();
        const double k = 0.45 + 0.55 * std::abs(n.dot(light));
        f.colour = Rgb{static_cast<std::uint8_t>(colour.r * k), static_cast<std::uint8_t>(colour.g * k),
                       static_cast<std::uint8_t>(colour.b * k)};
    }
    faces_.push_back(std::move(f));
}

void SceneViewRenderer::add_box(const Transform& T_scene_frame, const Eigen::Vector3d& c, const Eigen::Vector3d& h,
                                Rgb colour) {
    Eigen::Vector3d v[8];
    for (int i = 0; i < 8; ++i)
        v[i] = T_scene_frame * Eigen::Vector3d(c.x() + ((i & 1) ? h.x() : -h.x()), c.y() + ((i & 2) ? h.y() : -h.y()),
                                               c.z() + ((i & 4) ? h.z() : -h.z()));
    static constexpr int kFaces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                         {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    const Eigen::Vector3d centre = T_scene_frame * c;
    for (const auto& q : kFaces) {
        const Eigen::Vector3d mid = (v[q[0]] + v[q[1]] + v[q[2]] + v[q[3]]) / 4.0;
        // Seen from the camera (at the origin) only where the face's outward side points at it.
        if ((mid - centre).dot(mid) >= 0.0) continue;
        add_polygon({v[q[0]], v[q[1]], v[q[2]], v[q[3]]}, colour, true);
    }
}

bool SceneViewRenderer::project(const Eigen::Vector3d& p_target_mm, Eigen::Vector2d& out_px) const {
    const Eigen::Vector3d p = T_scene_target_ * p_target_mm;
    if (p.z() < kNearMm) return false;
    out_px = Eigen::Vector2d(options_.focal_px * p.x() / p.z() + principal_x(),
                             options_.focal_px * p.y() / p.z() + principal_y());
    return true;
}

void SceneViewRenderer::fill(const Face& face, std::uint8_t* luma, std::uint8_t* cb, std::uint8_t* cr) {
    std::vector<Eigen::Vector2d>& px = px_;
    px.clear();
    for (const auto& p : face.points) {
        if (p.z() < kNearMm) return;  // everything here stands well in front of the camera
        px.emplace_back(options_.focal_px * p.x() / p.z() + principal_x(),
                        options_.focal_px * p.y() / p.z() + principal_y());
    }
    const Ycc c = ycc_from_rgb(face.colour);
    const int w = options_.width, h = options_.height, cw = (w + 1) / 2, ch = (h + 1) / 2;
    fill_plane(luma, w, h, px, 1.0, c.y, xs_);
    fill_plane(cb, cw, ch, px, 0.5, c.cb, xs_);
    fill_plane(cr, cw, ch, px, 0.5, c.cr, xs_);
}

void SceneViewRenderer::render(const Transform& T_wrist_camera_target, std::uint8_t* luma, std::uint8_t* cb,
                               std::uint8_t* cr) {
    const int w = options_.width, h = options_.height;
    const std::size_t chroma = Yuv420Image::chroma_size(w, h);
    // Background: a wall above the horizon row, the table below (both flat).
    const Ycc wall = ycc_from_rgb(Rgb{70, 82, 100}), table = ycc_from_rgb(Rgb{110, 88, 64});
    const int horizon = h * 2 / 5, c_horizon = horizon / 2, cw = (w + 1) / 2;
    std::memset(luma, wall.y, static_cast<std::size_t>(horizon) * w);
    std::memset(luma + static_cast<std::ptrdiff_t>(horizon) * w, table.y, static_cast<std::size_t>(h - horizon) * w);
    std::memset(cb, wall.cb, static_cast<std::size_t>(c_horizon) * cw);
    std::memset(cb + static_cast<std::ptrdiff_t>(c_horizon) * cw, table.cb,
                chroma - static_cast<std::size_t>(c_horizon) * cw);
    std::memset(cr, wall.cr, static_cast<std::size_t>(c_horizon) * cw);
    std::memset(cr + static_cast<std::ptrdiff_t>(c_horizon) * cw, table.cr,
                chroma - static_cast<std::size_t>(c_horizon) * cw);

    // The tool: the wrist camera's body (its lens looking along +z) and the arm behind it.
    faces_.clear();
    const Transform T_scene_wrist = T_scene_target_ * T_wrist_camera_target.inverse();
    add_box(T_scene_wrist, Eigen::Vector3d(0, 0, -50), Eigen::Vector3d(35, 30, 50), Rgb{45, 45, 50});
    add_box(T_scene_wrist, Eigen::Vector3d(0, -20, -100), Eigen::Vector3d(10, 10, 20), Rgb{30, 30, 30});
    add_box(T_scene_wrist, Eigen::Vector3d(0, 55, -180), Eigen::Vector3d(45, 45, 150), Rgb{230, 120, 30});
    add_box(T_scene_wrist, Eigen::Vector3d(0, 120, 20), Eigen::Vector3d(15, 12, 60),
            Rgb{180, 180, 190});  // gripper finger

    // Back to front by mean depth; the card, its block and its discs as one piece at the card's
    // depth, in the order built (the tool never passes through the card).
    std::sort(faces_.begin(), faces_.end(), [](const Face& a, const Face& b) { return a.depth > b.depth; });
    const double card_depth = (T_scene_target_ * Eigen::Vector3d::Zero()).z();
    std::size_t i = 0;
    for (; i < faces_.size() && faces_[i].depth > card_depth; ++i) fill(faces_[i], luma, cb, cr);
    for (const Face& f : static_faces_) fill(f, luma, cb, cr);
    for (; i < faces_.size(); ++i) fill(faces_[i], luma, cb, cr);
}

}  // namespace teleaid
