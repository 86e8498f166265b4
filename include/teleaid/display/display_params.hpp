// [display] and [aid]: where the picture goes and how the aid is drawn (paper §3.2).
#pragma once

#include <string>

namespace teleaid {

struct DisplayParams {
    enum class Kind { fbdev, file };
    // centre: the camera view at video_scale, centred (or at video_x, video_y) above the text region;
    // wrist:  the camera view alone at the largest integer scale that fits above the text region,
    //         the reticles over its lower corners, clear of a target near the middle (issue 12);
    // paper:  the paper's Figure 6.2-2: the scene camera full-screen at the largest integer scale
    //         (640x480 on 1280x1024: 2x), the wrist view 1:1 with the whole aid in a corner.
    enum class Layout { centre, wrist, paper };
    enum class Corner { upper_right, upper_left, lower_right, lower_left };
    Kind kind = Kind::file;
    Layout layout = Layout::centre;
    Corner wrist_corner = Corner::upper_right;  // layout paper
    std::string device = "/dev/fb0";            // fbdev
    std::string file = "out/framebuffer.raw";   // file-backed framebuffer
    int file_width = 1280;                      // geometry and format of the file-backed framebuffer
    int file_height = 1024;
    std::string file_format = "xrgb8888";  // rgb565, rgb888, bgr888, xrgb8888, xbgr8888
    int file_line_length = 0;              // bytes per row of the file; 0: packed
    bool double_buffer = true;             // two buffers and a pan (fbdev: where the driver can)
    bool vsync = true;                     // fbdev: wait for vertical blank after each present
    int video_x = -1;                      // top-left of the camera view on screen; -1 centres it
    int video_y = -1;                      // (vertically: in the space above the text region)
    int video_scale = 1;                   // integer scale of the camera view (layout centre)
    std::string font = "/usr/share/consolefonts/Lat15-Terminus32x16.psf.gz";     // the text region
    std::string label_font = "/usr/share/consolefonts/Lat15-Terminus16.psf.gz";  // small readouts
};

// The six aid elements of §3.2, each switched on or off; and how they are drawn.
struct AidParams {
    bool crosshairs = true;
    bool wireframe = true;
    bool orientation_reticle = true;
    bool orientation_text = true;
    bool translation_reticle = true;
    bool translation_text = true;
    double reticle_px_per_deg = 6.0;  // orientation reticle displacement per degree
    double bar_px_per_mm = 2.0;       // translation bars' length per millimetre
    double reticle_max_px = 100.0;    // both reticles stop (and turn orange) this far out
    double tolerance_mm = 2.0;        // "within tolerance" when every translation error is inside
    double tolerance_deg = 1.0;       // and every rotation error (the paper accepted 0.2 cm, 1°)
};

}  // namespace teleaid
