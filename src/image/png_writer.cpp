#include "teleaid/image/png_writer.hpp"

#include <cmath>
#include <csetjmp>
#include <cstdio>

#include <png.h>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid {
namespace {

// Where libpng's error callback leaves its message before longjmp-ing back.
struct PngErrorBuffer {
    char message[256];
};

[[noreturn]] void on_png_error(png_structp png, png_const_charp msg) {
    auto* buf = static_cast<PngErrorBuffer*>(png_get_error_ptr(png));
    std::snprintf(buf->message, sizeof buf->message, "%s", msg ? msg : "libpng error");
    png_longjmp(png, 1);
}

void on_png_warning(png_structp, png_const_charp) {}  // warnings are not worth a log line here

// One row of pixels, whatever the source layout.
struct RowSource {
    const std::uint8_t* data;
    std::ptrdiff_t stride;
};

// libpng's output callback: appends to the std::string behind the io pointer. A failed append
// (bad_alloc) cannot unwind through libpng's C frames, so it is caught and reported as an error.
void append_to_string(png_structp png, png_bytep data, png_size_t length) {
    auto* out = static_cast<std::string*>(png_get_io_ptr(png));
    try {
        out->append(reinterpret_cast<const char*>(data), length);
    } catch (...) {
        png_error(png, "out of memory");
    }
}
void flush_nothing(png_structp) {}

// The libpng part. longjmp skips destructors, so this frame holds only trivially destructible
// locals; everything that owns memory lives in the caller. Returns false with `err` filled.
bool encode_png(std::string* out, int width, int height, int color_type, RowSource rows, const PngOptions* options,
                PngErrorBuffer* err) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, err, on_png_error, on_png_warning);
    if (!png) {
        std::snprintf(err->message, sizeof err->message, "out of memory");
        return false;
    }
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        std::snprintf(err->message, sizeof err->message, "out of memory");
        return false;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_set_write_fn(png, out, append_to_string, flush_nothing);
    png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8, color_type,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (options->compression_level >= 0) png_set_compression_level(png, options->compression_level);
    if (options->dpi > 0.0) {
        constexpr double kMmPerInch = 25.4;
        const auto ppm = static_cast<png_uint_32>(std::lround(options->dpi / kMmPerInch * 1000.0));  // per metre
        png_set_pHYs(png, info, ppm, ppm, PNG_RESOLUTION_METER);
    }
    png_write_info(png, info);
    for (int y = 0; y < height; ++y) png_write_row(png, rows.data + static_cast<std::ptrdiff_t>(y) * rows.stride);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return true;
}

Result<std::string> encode(const std::string& name, int width, int height, int color_type, RowSource rows,
                           const PngOptions& options) {
    std::string bytes;
    PngErrorBuffer err{};
    if (!encode_png(&bytes, width, height, color_type, rows, &options, &err))
        return make_error(name + ": PNG encoding failed: libpng: " + err.message);
    return bytes;
}

Result<void> write_png_file(const std::string& path, int width, int height, int color_type, RowSource rows,
                            const PngOptions& options) {
    auto bytes = encode(path, width, height, color_type, rows, options);
    if (!bytes) return bytes.error();
    if (auto r = write_file_atomically(path, *bytes); !r)
        return make_error(path + ": PNG write failed: " + r.message());
    return {};
}

}  // namespace

Result<void> write_png(const std::string& path, const RgbImage& image, const PngOptions& options) {
    if (image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3 ||
        image.empty())
        return make_error(path + ": cannot write an empty or inconsistent RGB image");
    return write_png_file(path, image.width, image.height, PNG_COLOR_TYPE_RGB,
                          RowSource{image.rgb.data(), static_cast<std::ptrdiff_t>(image.width) * 3}, options);
}

Result<void> write_png_gray(const std::string& path, ImageView image, const PngOptions& options) {
    if (image.empty() || image.stride < image.width) return make_error(path + ": cannot write an empty image");
    return write_png_file(path, image.width, image.height, PNG_COLOR_TYPE_GRAY,
                          RowSource{image.data, static_cast<std::ptrdiff_t>(image.stride)}, options);
}

}  // namespace teleaid
