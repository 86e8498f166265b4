// Packed pixel formats: names, checks, packing colours.
#include <cstring>

#include "teleaid/display/framebuffer.hpp"

namespace teleaid {

PixelFormat pixel_format_rgb565() { return PixelFormat{2, {11, 5}, {5, 6}, {0, 5}, {0, 0}}; }
PixelFormat pixel_format_rgb888() { return PixelFormat{3, {16, 8}, {8, 8}, {0, 8}, {0, 0}}; }
PixelFormat pixel_format_bgr888() { return PixelFormat{3, {0, 8}, {8, 8}, {16, 8}, {0, 0}}; }
PixelFormat pixel_format_xrgb8888() { return PixelFormat{4, {16, 8}, {8, 8}, {0, 8}, {0, 0}}; }
PixelFormat pixel_format_xbgr8888() { return PixelFormat{4, {0, 8}, {8, 8}, {16, 8}, {0, 0}}; }

namespace {
struct NamedFormat {
    const char* name;
    PixelFormat (*make)();
};
constexpr NamedFormat kFormats[] = {{"rgb565", pixel_format_rgb565},
                                    {"rgb888", pixel_format_rgb888},
                                    {"bgr888", pixel_format_bgr888},
                                    {"xrgb8888", pixel_format_xrgb8888},
                                    {"xbgr8888", pixel_format_xbgr8888}};

std::uint32_t field_bits(ColourField f, std::uint8_t v) {
    if (f.length <= 0) return 0;
    return (static_cast<std::uint32_t>(v) >> (8 - f.length)) << f.offset;
}

std::uint8_t field_value(ColourField f, std::uint32_t pixel) {
    if (f.length <= 0) return 0;
    const std::uint32_t mask = (1u << f.length) - 1u;
    std::uint32_t v = (pixel >> f.offset) & mask;
    // Expand to 8 bits by repeating the high bits (31 in 5 bits → 255).
    std::uint32_t out = 0;
    int have = 0;
    while (have < 8) {
        const int shift = 8 - have - f.length;
        out |= shift >= 0 ? v << shift : v >> -shift;
        have += f.length;
    }
    return static_cast<std::uint8_t>(out & 0xFF);
}
}  // namespace

Result<PixelFormat> parse_pixel_format(std::string_view name) {
    for (const auto& f : kFormats)
        if (name == f.name) return f.make();
    return make_error("unknown pixel format '" + std::string(name) +
                      "' (rgb565, rgb888, bgr888, xrgb8888 or xbgr8888)");
}

const char* pixel_format_name(const PixelFormat& format) {
    for (const auto& f : kFormats) {
        PixelFormat g = f.make();
        g.transp = format.transp;  // an alpha channel does not change the name
        if (g == format) return f.name;
    }
    return "custom";
}

Result<void> check_pixel_format(const PixelFormat& f) {
    if (f.bytes_per_pixel < 2 || f.bytes_per_pixel > 4)
        return make_error(std::to_string(8 * f.bytes_per_pixel) + " bits per pixel (teleaid draws 16, 24 or 32)");
    const int bits = 8 * f.bytes_per_pixel;
    for (const ColourField c : {f.red, f.green, f.blue}) {
        if (c.length < 1 || c.length > 8 || c.offset < 0 || c.offset + c.length > bits)
            return make_error("colour field offset " + std::to_string(c.offset) + " length " +
                              std::to_string(c.length) + " does not fit a " + std::to_string(bits) +
                              "-bit pixel of 1..8-bit channels");
    }
    if (f.transp.length < 0 || f.transp.offset < 0 || f.transp.offset + f.transp.length > bits)
        return make_error("transparency field outside the pixel");
    return {};
}

std::uint32_t pack_colour(const PixelFormat& f, Rgb c) {
    std::uint32_t v = field_bits(f.red, c.r) | field_bits(f.green, c.g) | field_bits(f.blue, c.b);
    if (f.transp.length > 0) v |= (f.transp.length >= 32 ? ~0u : ((1u << f.transp.length) - 1u)) << f.transp.offset;
    return v;
}

Rgb unpack_colour(const PixelFormat& f, std::uint32_t pixel) {
    return Rgb{field_value(f.red, pixel), field_value(f.green, pixel), field_value(f.blue, pixel)};
}

std::uint32_t load_pixel(const std::uint8_t* p, int bytes_per_pixel) {
    std::uint32_t v = 0;
    for (int i = 0; i < bytes_per_pixel; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
    return v;
}

void store_pixel(std::uint8_t* p, int bytes_per_pixel, std::uint32_t v) {
    for (int i = 0; i < bytes_per_pixel; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

}  // namespace teleaid
