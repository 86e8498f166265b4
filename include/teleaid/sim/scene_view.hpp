// The synthetic scene camera's picture (issue 12, paper §6.2): a fixed colour camera standing
// behind and to the right of the task, seeing the card on its mounting block and a simple model
// of the tool, the wrist camera on the end of the arm. Flat-shaded convex polygons drawn back to
// front (painter's algorithm) straight into planar Y'CbCr 4:2:0, chroma at half resolution: cheap
// enough to render every frame (a few hundred µs at 640×480), nothing like the wrist camera's
// physically careful renderer.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/draw.hpp"

namespace teleaid {

struct SceneViewOptions {
    int width = 640;
    int height = 480;
    double focal_px = 560.0;  // pinhole, no distortion (about 60° across 640 px)
    // Where the point it is aimed at lands, as a fraction of the picture: left of and below the
    // centre, so that in layout "paper" the task is clear of the wrist view (upper right).
    double aim_x = 0.40;
    double aim_y = 0.58;
    // The scene camera's place, mm, relative to the card's centre in the frame of the tool's
    // home pose (Trajectory::home_pose()): behind = from the card towards the tool and beyond
    // it, right = the home camera's image right, above = its image up. It is aimed half-way
    // between the card and the tool's home.
    double behind_mm = 1200.0;
    double right_mm = 1100.0;
    double above_mm = 250.0;
};

class SceneViewRenderer {
public:
    // `T_home_camera_target`: the wrist camera's home pose (the directions above are its own).
    SceneViewRenderer(const TargetModel& target, const SceneViewOptions& options,
                      const Transform& T_home_camera_target);

    // One picture: `luma` width × height (stride = width), `cb`, `cr` ceil(w/2) × ceil(h/2)
    // (stride ceil(w/2)); the tool where the wrist camera is (T_camera_target: the wrist
    // camera's pose, camera from target).
    void render(const Transform& T_wrist_camera_target, std::uint8_t* luma, std::uint8_t* cb, std::uint8_t* cr);

    // Where a point of the target's frame lands in the scene picture (px); false behind the camera.
    bool project(const Eigen::Vector3d& p_target_mm, Eigen::Vector2d& out_px) const;
    const Transform& T_scene_target() const { return T_scene_target_; }
    double principal_x() const { return options_.aim_x * options_.width; }
    double principal_y() const { return options_.aim_y * options_.height; }

private:
    struct Face {
        std::vector<Eigen::Vector3d> points;  // in the scene camera's frame, mm
        Rgb colour;
        double depth = 0.0;  // mean z, for the back-to-front order
    };
    // A box (centre and half sizes in `frame`'s coordinates), its faces turned towards the camera.
    void add_box(const Transform& T_scene_frame, const Eigen::Vector3d& centre, const Eigen::Vector3d& half,
                 Rgb colour);
    void add_polygon(const std::vector<Eigen::Vector3d>& points_scene, Rgb colour, bool shade);
    void fill(const Face& face, std::uint8_t* luma, std::uint8_t* cb, std::uint8_t* cr);

    TargetModel target_;
    SceneViewOptions options_;
    Transform T_scene_target_;
    std::vector<Face> static_faces_;  // the card and its block: the same every frame
    std::vector<Face> faces_;
    std::vector<double> xs_;           // scanline crossings, reused
    std::vector<Eigen::Vector2d> px_;  // a face's corners in the picture, reused
};

}  // namespace teleaid
