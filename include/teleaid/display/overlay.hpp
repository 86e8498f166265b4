// The aid elements of paper §3.2, drawn onto a Canvas: the geometry and colours every picture
// of the operator display uses (tests read them back from pixels).
//
// Sign conventions (the error is T_tool_goaltool, the motion still to make): the moving "T"
// and the error bars point where the goal is. Yaw error > 0 (turn right, about the tool's y
// axis, down) moves the T right; pitch error > 0 (tip up, about x) moves it up; roll error > 0
// (about z, forward; x turns toward y) turns it clockwise on screen. X error > 0 grows the
// horizontal bar to the right, Y error > 0 the vertical bar downward; the reference crosshair
// is cyan while the goal is ahead (Z > 0, move in), magenta while it is behind (Z < 0, back
// off) and green within tolerance.
#pragma once

#include <Eigen/Core>

#include "teleaid/display/aid_frame.hpp"
#include "teleaid/display/canvas.hpp"
#include "teleaid/display/font.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"

namespace teleaid {

namespace aid_colour {
inline constexpr Rgb kCrosshair[kTargetPoints] = {
    {255, 64, 64}, {64, 255, 64}, {64, 160, 255}, {255, 255, 0}, {255, 64, 255}};  // P1..P5
inline constexpr Rgb kWireframe{0, 230, 255};
inline constexpr Rgb kGoalOutline{255, 150, 0};
inline constexpr Rgb kReference{255, 255, 255};
inline constexpr Rgb kReferenceIdle{150, 150, 150};  // no pose or no goal: nothing to compare
inline constexpr Rgb kMovingT{255, 210, 0};
inline constexpr Rgb kBar{255, 210, 0};
inline constexpr Rgb kOffScale{255, 110, 0};  // a reticle at its end stop: the error is larger
inline constexpr Rgb kWithin{0, 235, 0};
inline constexpr Rgb kDepthForward{0, 220, 255};  // Z > 0: the goal is ahead
inline constexpr Rgb kDepthBack{255, 40, 200};    // Z < 0: the goal is behind
inline constexpr Rgb kHalo{0, 0, 0};
inline constexpr Rgb kText{235, 235, 235};
inline constexpr Rgb kTextDim{140, 140, 140};
inline constexpr Rgb kWarn{255, 200, 0};
inline constexpr Rgb kAlarm{255, 60, 60};
inline constexpr Rgb kBackground{0, 0, 0};
}  // namespace aid_colour

// The upside-down T of the orientation reticle, in screen pixels. The moving T's crossbar is
// centred on its anchor; the hollow reference is the same T grown by `gap`, drawn `outline` wide.
struct TShape {
    double bar_length = 80.0;
    double bar_thickness = 10.0;
    double stem_width = 10.0;
    double stem_height = 56.0;  // from the crossbar's centre line to the stem's top
    double gap = 2.0;           // between the filled T at zero error and the reference outline
    double outline = 2.0;
};

// Where things are on the screen (computed by the compositor from the screen, the video size
// and DisplayParams).
struct OverlayLayout {
    Rect screen;                         // 0, 0, width, height
    Rect video;                          // the camera view (may reach past the screen; drawing is clipped)
    int scale = 1;                       // camera pixels → screen pixels
    Rect aid_area;                       // everything above the text region: where the overlay may draw
    Rect text;                           // the text region at the bottom
    Point2 orientation_anchor;           // centre of the reference T's crossbar
    Point2 translation_centre;           // centre of the reference crosshair
    int crosshair_arm_px = 24;           // reference crosshair half size
    bool reticles_beside_video = false;  // in the margins (captioned), not over the picture
    Rect scene;                          // layout paper: the scene camera's view (empty otherwise)
    int scene_scale = 1;
    TShape t_shape;
};

// A camera pixel (distorted image, centre convention) → screen coordinates.
inline Point2 screen_from_camera(const OverlayLayout& l, const Eigen::Vector2d& uv) {
    const double s = l.scale;
    return Point2{l.video.x + s * uv.x() + 0.5 * (s - 1.0), l.video.y + s * uv.y() + 0.5 * (s - 1.0)};
}

// The moving T's placement for an error: offset of its anchor from the reference (clamped to
// ±reticle_max_px per axis; `clamped` says so) and its rotation (radians, clockwise on screen).
struct TPlacement {
    Point2 offset;
    double rotation = 0.0;
    bool clamped = false;
};
TPlacement t_placement(const PoseError& error, const AidParams& aid);

// The screen end points of the translation bars (relative to the reference centre).
struct BarPlacement {
    double x_px = 0.0;
    double y_px = 0.0;
    bool clamped_x = false;
    bool clamped_y = false;
};
BarPlacement bar_placement(const PoseError& error, const AidParams& aid);

// The elements. Each draws only where `canvas` allows (the caller sets the clip).
void draw_crosshairs(Canvas& canvas, const OverlayLayout& layout, const TrackResult& track);
void draw_wireframe(Canvas& canvas, const OverlayLayout& layout, const CameraModel& camera, const TargetModel& target,
                    const Transform& T_camera_target, Rgb colour, bool dashed);
// `error` null: no pose or no goal (the reference alone, dimmed).
void draw_orientation_reticle(Canvas& canvas, const OverlayLayout& layout, const AidParams& aid, const PoseError* error,
                              bool within_tolerance, const Font& label_font);
void draw_translation_reticle(Canvas& canvas, const OverlayLayout& layout, const AidParams& aid, const PoseError* error,
                              const Font& label_font);

// Every translation error within tolerance_mm and every rotation error within tolerance_deg.
bool is_within_tolerance(const PoseError& error, const AidParams& aid);

}  // namespace teleaid
