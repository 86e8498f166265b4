// The screen the operator looks at: a Framebuffer owns pixel memory in some packed RGB format
// (fbdev's bitfields) and shows it. All drawing goes into back_buffer(), then present() shows
// it (a pan to the other half where there are two buffers, a copy of the changed rows where
// there is one). The Linux fbdev kind (fbdev_framebuffer.hpp) and the file-backed kind
// (file_framebuffer.hpp) share every line of drawing code: they only differ in present().
//
// Thread rules: a Framebuffer is used by one thread (the display thread) only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "teleaid/image/draw.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// One colour channel of a packed pixel: `length` bits starting at bit `offset` of the pixel
// value, the pixel value being stored little-endian in bytes_per_pixel bytes (fbdev's
// fb_bitfield, DRM's fourcc naming).
struct ColourField {
    int offset = 0;
    int length = 0;
    bool operator==(const ColourField&) const = default;
};

struct PixelFormat {
    int bytes_per_pixel = 4;  // 2, 3 or 4
    ColourField red{16, 8};
    ColourField green{8, 8};
    ColourField blue{0, 8};
    ColourField transp{0, 0};  // set to all ones when the format has it (opaque)

    bool operator==(const PixelFormat&) const = default;
};

// The named formats (DRM fourcc meanings: components listed from the most significant bit).
PixelFormat pixel_format_rgb565();    // 16 bpp: R 11..15, G 5..10, B 0..4
PixelFormat pixel_format_rgb888();    // 24 bpp: bytes B, G, R in memory
PixelFormat pixel_format_bgr888();    // 24 bpp: bytes R, G, B in memory
PixelFormat pixel_format_xrgb8888();  // 32 bpp: bytes B, G, R, X
PixelFormat pixel_format_xbgr8888();  // 32 bpp: bytes R, G, B, X
// "rgb565", "rgb888", "bgr888", "xrgb8888", "xbgr8888" (the config's names).
Result<PixelFormat> parse_pixel_format(std::string_view name);
// The config name of a format, or "custom" (e.g. an fbdev mode with other bitfields).
const char* pixel_format_name(const PixelFormat& f);
// A format a framebuffer can be drawn in: 2–4 bytes, every channel 1–8 bits inside the pixel.
Result<void> check_pixel_format(const PixelFormat& f);

// An RGB colour packed into a pixel value of the format, and back (channels wider than their
// field are truncated; narrow fields are expanded by bit replication, so white stays 255).
std::uint32_t pack_colour(const PixelFormat& f, Rgb c);
Rgb unpack_colour(const PixelFormat& f, std::uint32_t pixel);
std::uint32_t load_pixel(const std::uint8_t* p, int bytes_per_pixel);
void store_pixel(std::uint8_t* p, int bytes_per_pixel, std::uint32_t v);

// A borrowed window into packed pixels: `line_length` bytes from one row to the next (it may
// exceed width · bytes_per_pixel; the bytes past the row's width are never touched).
struct PixelView {
    std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int line_length = 0;
    PixelFormat format;

    std::uint8_t* row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * line_length; }
    std::uint8_t* at(int x, int y) const { return row(y) + static_cast<std::ptrdiff_t>(x) * format.bytes_per_pixel; }
    Rgb rgb_at(int x, int y) const { return unpack_colour(format, load_pixel(at(x, y), format.bytes_per_pixel)); }
    bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
};

// The rows [begin, end) of the screen that changed since the last present() (a hint: a copying
// framebuffer copies only these; a panning one ignores it).
struct RowSpan {
    int begin = 0;
    int end = 1 << 30;
};

class Framebuffer {
public:
    virtual ~Framebuffer() = default;
    Framebuffer(const Framebuffer&) = delete;
    Framebuffer& operator=(const Framebuffer&) = delete;

    // The buffer to draw the next picture into. It keeps what was drawn into it last time it
    // was the back buffer (buffer_age() presents ago), so unchanged regions need no redraw.
    virtual PixelView back_buffer() = 0;
    // The picture on the screen now (for snapshots).
    virtual PixelView shown_buffer() = 0;
    // Shows the back buffer; after it back_buffer() is the other buffer (two) or the same
    // shadow (one). Waits for vertical blank where the device has it.
    virtual Result<void> present(RowSpan changed = {}) = 0;

    // Which buffer back_buffer() is (0 .. buffer_count()-1): the compositor keeps per-buffer
    // records of what each one holds.
    virtual int back_index() const = 0;
    virtual int buffer_count() const = 0;
    // "/dev/fb0" or the file's path, for messages.
    virtual const std::string& name() const = 0;

    int width() const { return width_; }
    int height() const { return height_; }
    const PixelFormat& format() const { return format_; }
    // CLOCK_MONOTONIC ns when the last present() was called and when it returned (on screen:
    // after the pan or copy, and after vsync where waited for).
    std::int64_t present_start_ns() const { return present_start_ns_; }
    std::int64_t shown_ns() const { return shown_ns_; }
    std::uint64_t presents() const { return presents_; }

protected:
    Framebuffer() = default;
    int width_ = 0;
    int height_ = 0;
    PixelFormat format_;
    std::int64_t present_start_ns_ = 0;
    std::int64_t shown_ns_ = 0;
    std::uint64_t presents_ = 0;
};

}  // namespace teleaid
