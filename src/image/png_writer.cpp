#include "teleaid/image/png_writer.hpp"

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>

#include <png.h>
#include <unistd.h>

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

// The libpng part. longjmp skips destructors, so this frame holds only trivially destructible
// locals; everything that owns memory lives in the caller. Returns false with `err` filled.
bool encode_png(std::FILE* f, int width, int height, int color_type, RowSource rows, PngErrorBuffer* err) {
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
    png_init_io(png, f);
    png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8, color_type,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    // Snapshots are written while the operator waits: favour speed over the last few percent.
    png_set_compression_level(png, 3);
    png_write_info(png, info);
    for (int y = 0; y < height; ++y) png_write_row(png, rows.data + static_cast<std::ptrdiff_t>(y) * rows.stride);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return true;
}

std::string errno_text() { return std::strerror(errno); }

Result<void> write_png_atomic(const std::string& path, int width, int height, int color_type, RowSource rows) {
    if (width <= 0 || height <= 0 || rows.data == nullptr) return make_error(path + ": cannot write an empty image");
    const std::string tmp = path + ".tmp." + std::to_string(::getpid());
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) return make_error(path + ": cannot create " + tmp + ": " + errno_text());

    PngErrorBuffer err{};
    std::string why;
    bool ok = encode_png(f, width, height, color_type, rows, &err);
    if (!ok) why = std::string("libpng: ") + err.message;
    // Data must be on disk before the rename makes it visible under the real name.
    if (ok && (std::fflush(f) != 0 || ::fsync(::fileno(f)) != 0)) {
        ok = false;
        why = errno_text();
    }
    if (std::fclose(f) != 0 && ok) {
        ok = false;
        why = errno_text();
    }
    if (!ok) {
        std::remove(tmp.c_str());
        return make_error(path + ": PNG write failed: " + why);
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        why = errno_text();
        std::remove(tmp.c_str());
        return make_error(path + ": cannot rename " + tmp + ": " + why);
    }
    return {};
}

}  // namespace

Result<void> write_png(const std::string& path, const RgbImage& image) {
    if (image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3 ||
        image.empty())
        return make_error(path + ": cannot write an empty or inconsistent RGB image");
    return write_png_atomic(path, image.width, image.height, PNG_COLOR_TYPE_RGB,
                            RowSource{image.rgb.data(), static_cast<std::ptrdiff_t>(image.width) * 3});
}

Result<void> write_png_gray(const std::string& path, ImageView image) {
    if (image.empty() || image.stride < image.width) return make_error(path + ": cannot write an empty image");
    return write_png_atomic(path, image.width, image.height, PNG_COLOR_TYPE_GRAY,
                            RowSource{image.data, static_cast<std::ptrdiff_t>(image.stride)});
}

}  // namespace teleaid
