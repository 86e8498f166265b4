// The operator's screen for one frame: the live grey video and the aid over it (paper §3.2),
// composed into a Framebuffer's back buffer and presented.
//
// Layout (Figure 3.2-1): the camera view at an integer scale, centred by default in the space
// above the text region; the text region across the bottom (translation text, orientation
// text, tracker state, goal, frame rate); the orientation reticle left of centre and the
// translation reticle right of centre (in the black margins beside the video when they are
// wide enough, over the video otherwise). The video is always drawn: a lost target only
// changes what the aid says.
//
// Speed: the grey → pixel conversion runs row by row through a 256-entry table per format
// (SSE2 for 16- and 32-bit formats at scale 1); the text region is redrawn field by field only
// when a field's text changed in that buffer; what the overlay drew outside the video last
// time in a buffer is erased there, nothing else. compose() allocates nothing.
//
// Thread rules: one Compositor per display thread; compose() is called from that thread only,
// with a Framebuffer used by that thread only. The AidFrame and the video view are only read
// during the call.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "teleaid/display/aid_frame.hpp"
#include "teleaid/display/display_params.hpp"
#include "teleaid/display/font.hpp"
#include "teleaid/display/framebuffer.hpp"
#include "teleaid/display/overlay.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/image/yuv.hpp"

namespace teleaid {

struct ComposeTimes {
    std::int64_t start_ns = 0;  // compose() entered
    std::int64_t end_ns = 0;    // picture drawn, present() called
    std::int64_t shown_ns = 0;  // present() returned (after pan / copy / vsync)
};

// Grey → packed pixel rows for one format: a 256-entry table, and SSE2 where it applies.
class GreyConverter {
public:
    explicit GreyConverter(const PixelFormat& format = PixelFormat{});
    const PixelFormat& format() const { return format_; }
    // n grey pixels → n packed pixels.
    void convert(const std::uint8_t* grey, std::uint8_t* out, int n) const;
    // The table-only path (the reference the SSE2 and NEON paths are tested against).
    void convert_scalar(const std::uint8_t* grey, std::uint8_t* out, int n) const;
    // Whether convert() takes a vector path for this format (32 bpp with byte channels, or 16 bpp).
    bool vectorised() const { return vector_32_ || vector_16_; }
    // Each grey pixel repeated `scale` times; the output starts `skip` output pixels into the
    // repeated row and is n pixels long.
    void convert_scaled(const std::uint8_t* grey, std::uint8_t* out, int skip, int n, int scale) const;
    std::uint32_t lut(std::uint8_t g) const { return lut_[g]; }

private:
    PixelFormat format_;
    std::array<std::uint32_t, 256> lut_{};
    bool vector_32_ = false;  // 32 bpp, 8-bit channels on byte boundaries
    bool vector_16_ = false;  // 16 bpp
};

class Compositor {
public:
    // Loads display.font and display.label_font (the built-in font scaled, with a warning,
    // where a file cannot be read).
    Compositor(const DisplayParams& display, const CameraModel& camera, const TargetModel& target);
    Compositor(const DisplayParams& display, const CameraModel& camera, const TargetModel& target, Font font,
               Font label_font);
    Compositor(const Compositor&) = delete;
    Compositor& operator=(const Compositor&) = delete;

    // Draws `video` (camera-sized grey) and the aid into fb's back buffer and presents it.
    // A present() error (the device went away) is returned; the picture is then lost.
    Result<ComposeTimes> compose(ImageView video, const AidFrame& aid, Framebuffer& fb);
    // The same drawing into any pixel view, without presenting. `buffer` says which buffer it
    // is (the per-buffer records of what is already there); the returned span is the rows changed.
    RowSpan draw(ImageView video, const AidFrame& aid, const PixelView& screen, int buffer = 0);
    // Forget what every buffer holds (the next draw repaints everything).
    void invalidate();
    // Layout paper: the scene camera's picture the next draws show, in any Y'CbCr layout
    // (borrowed until the next call; empty: no scene picture, the scene area shows `sign`, by
    // default "NO SCENE CAMERA"; a string literal, kept). Allocates only when the size grows.
    void set_scene(const YCbCrView& scene, const char* sign = nullptr);

    // The layout of the last draw (valid after the first one).
    const OverlayLayout& layout() const { return layout_; }
    // The layout for a screen and video size (what draw() uses).
    OverlayLayout layout_for(int screen_width, int screen_height, int video_width, int video_height) const;
    const Font& font() const { return font_; }
    const Font& label_font() const { return label_font_; }

private:
    static constexpr int kBuffers = 3;
    static constexpr int kMaxDirty = 8;
    enum Field { kTranslation, kOrientation, kState, kGoal, kRateTop, kRateBottom, kFieldCount };
    struct FieldText {
        std::array<char, 96> text{};
        Rgb colour;
        std::uint64_t hash = 0;
    };
    struct BufferRecord {
        bool valid = false;
        std::array<std::uint64_t, kFieldCount> field_hash{};
        std::array<Rect, kMaxDirty> dirty{};
        int dirty_count = 0;
    };

    void relayout(int screen_width, int screen_height, int video_width, int video_height, const PixelFormat& format);
    void format_fields(const AidFrame& aid);
    Rect field_rect(Field f) const;
    void draw_video(ImageView video, const PixelView& screen) const;
    void draw_signs(Canvas& canvas, const AidFrame& aid);
    void draw_scene(Canvas& canvas, const PixelView& screen);

    DisplayParams display_;
    CameraModel camera_;
    TargetModel target_;
    Font font_;
    Font label_font_;
    const Font* text_font_ = &font_;  // font_ where 80 columns fit, label_font_ on narrow screens
    GreyConverter converter_;
    OverlayLayout layout_;
    int layout_key_[6] = {-1, -1, -1, -1, -1, -1};
    YCbCrView scene_;
    const char* scene_sign_ = "NO SCENE CAMERA";
    int scene_width_ = 0, scene_height_ = 0;  // of the last scene picture (0: none yet, the camera's size)
    std::vector<std::uint32_t> scene_row_;    // one scene row converted, before scaling
    std::array<BufferRecord, kBuffers> buffers_{};
    std::array<FieldText, kFieldCount> fields_{};
    // Contrast controls: shown for a few seconds after they change.
    int last_threshold_offset_ = 0;
    int last_min_contrast_ = 0;
    std::int64_t contrast_changed_ns_ = 0;
    bool contrast_seen_ = false;
};

}  // namespace teleaid
