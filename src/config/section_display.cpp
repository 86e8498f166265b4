#include "sections.hpp"
#include "teleaid/display/framebuffer.hpp"

namespace teleaid::config_detail {

void read_display_section(Reader& r, const Section& s, Config& cfg) {
    DisplayParams& p = cfg.display;
    r.only_keys(
        s, {"kind", "layout", "wrist_corner", "device", "file", "file_width", "file_height", "file_format",
            "file_line_length", "double_buffer", "vsync", "video_x", "video_y", "video_scale", "font", "label_font"});
    int kind = static_cast<int>(p.kind);
    r.choice(s, "kind", kind, {"fbdev", "file"});
    p.kind = static_cast<DisplayParams::Kind>(kind);
    int layout = static_cast<int>(p.layout);
    r.choice(s, "layout", layout, {"centre", "wrist", "paper"});
    p.layout = static_cast<DisplayParams::Layout>(layout);
    int corner = static_cast<int>(p.wrist_corner);
    r.choice(s, "wrist_corner", corner, {"upper_right", "upper_left", "lower_right", "lower_left"});
    p.wrist_corner = static_cast<DisplayParams::Corner>(corner);
    r.string(s, "device", p.device);
    r.string(s, "file", p.file);
    r.integer(s, "file_width", p.file_width, 16, 8192);
    r.integer(s, "file_height", p.file_height, 16, 8192);
    int format = 3;
    r.choice(s, "file_format", format, {"rgb565", "rgb888", "bgr888", "xrgb8888", "xbgr8888"});
    r.string(s, "file_format", p.file_format);
    r.integer(s, "file_line_length", p.file_line_length, 0, 65536);
    if (!r.failed() && p.file_line_length != 0) {
        const auto f = parse_pixel_format(p.file_format);
        if (f.ok() && p.file_line_length < p.file_width * f->bytes_per_pixel)
            r.fail_key(r.line_of(s, "file_line_length"), s, "file_line_length",
                       "must be 0 or at least file_width × bytes per pixel (" +
                           std::to_string(p.file_width * f->bytes_per_pixel) + ")");
    }
    r.boolean(s, "double_buffer", p.double_buffer);
    r.boolean(s, "vsync", p.vsync);
    r.integer(s, "video_x", p.video_x, -1, 8192);
    r.integer(s, "video_y", p.video_y, -1, 8192);
    r.integer(s, "video_scale", p.video_scale, 1, 8);
    r.string(s, "font", p.font);
    r.string(s, "label_font", p.label_font);
}

void read_aid_section(Reader& r, const Section& s, Config& cfg) {
    AidParams& p = cfg.aid;
    r.only_keys(s, {"crosshairs", "wireframe", "orientation_reticle", "orientation_text", "translation_reticle",
                    "translation_text", "reticle_px_per_deg", "bar_px_per_mm", "reticle_max_px", "tolerance_mm",
                    "tolerance_deg"});
    r.boolean(s, "crosshairs", p.crosshairs);
    r.boolean(s, "wireframe", p.wireframe);
    r.boolean(s, "orientation_reticle", p.orientation_reticle);
    r.boolean(s, "orientation_text", p.orientation_text);
    r.boolean(s, "translation_reticle", p.translation_reticle);
    r.boolean(s, "translation_text", p.translation_text);
    r.number(s, "reticle_px_per_deg", p.reticle_px_per_deg, kPositive);
    r.number(s, "bar_px_per_mm", p.bar_px_per_mm, kPositive);
    r.number(s, "reticle_max_px", p.reticle_max_px, Range{8.0, 2000.0});
    r.number(s, "tolerance_mm", p.tolerance_mm, kPositive);
    r.number(s, "tolerance_deg", p.tolerance_deg, kPositive);
}

}  // namespace teleaid::config_detail
