#include "teleaid/display/screen_recorder.hpp"

#include <algorithm>
#include <cmath>

#include "teleaid/image/png_writer.hpp"

namespace teleaid {

void read_screen(const PixelView& screen, RgbImage& out) {
    if (out.width != screen.width || out.height != screen.height) out = RgbImage(screen.width, screen.height);
    for (int y = 0; y < screen.height; ++y) {
        std::uint8_t* dst = out.row(y);
        for (int x = 0; x < screen.width; ++x, dst += 3) {
            const Rgb c = screen.rgb_at(x, y);
            dst[0] = c.r;
            dst[1] = c.g;
            dst[2] = c.b;
        }
    }
}

Result<void> write_screen_png(const std::string& path, const PixelView& screen) {
    RgbImage image;
    read_screen(screen, image);
    return write_png(path, image);
}

Result<std::unique_ptr<ScreenRecorder>> ScreenRecorder::create_y4m(const std::string& path, int width, int height,
                                                                   int fps_num, int fps_den) {
    if (width < 1 || height < 1) return make_error(path + ": no screen to record");
    std::unique_ptr<ScreenRecorder> r(new ScreenRecorder());
    r->path_ = path;
    r->width_ = width;
    r->height_ = height;
    // No rate known: 30 fps (players need some F token).
    auto writer = Y4mWriter::create(path, width, height, fps_num > 0 ? fps_num : 30, fps_den > 0 ? fps_den : 1,
                                    Y4mWriter::Chroma::k420jpeg);
    if (!writer) return writer.error();
    r->writer_ = std::move(writer).value();
    const int cw = (width + 1) / 2, ch = (height + 1) / 2;
    r->planes_.assign(static_cast<std::size_t>(width) * height + 2u * cw * ch, 0);
    r->chroma_sums_.assign(static_cast<std::size_t>(cw) * 3, 0);
    return r;
}

ScreenRecorder::~ScreenRecorder() = default;

Result<void> ScreenRecorder::write(const PixelView& screen) {
    if (!writer_) return make_error(path_ + ": already closed");
    if (screen.width != width_ || screen.height != height_)
        return make_error(path_ + ": screen is " + std::to_string(screen.width) + "x" + std::to_string(screen.height) +
                          ", the recording " + std::to_string(width_) + "x" + std::to_string(height_));
    const int cw = (width_ + 1) / 2, ch = (height_ + 1) / 2;
    std::uint8_t* yp = planes_.data();
    std::uint8_t* cb = yp + static_cast<std::size_t>(width_) * height_;
    std::uint8_t* cr = cb + static_cast<std::size_t>(cw) * ch;
    auto clamp8 = [](int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); };
    for (int cy = 0; cy < ch; ++cy) {
        std::fill(chroma_sums_.begin(), chroma_sums_.end(), 0);
        for (int y = 2 * cy; y < std::min(2 * cy + 2, height_); ++y)
            for (int x = 0; x < width_; ++x) {
                const Rgb c = screen.rgb_at(x, y);
                // JFIF full-range BT.601, fixed point (16 fractional bits).
                const int luma = (19595 * c.r + 38470 * c.g + 7471 * c.b + 32768) >> 16;
                yp[static_cast<std::size_t>(y) * width_ + x] = clamp8(luma);
                int* s = &chroma_sums_[static_cast<std::size_t>(x / 2) * 3];
                s[0] += -11059 * c.r - 21709 * c.g + 32768 * c.b;
                s[1] += 32768 * c.r - 27439 * c.g - 5329 * c.b;
                s[2] += 1;
            }
        for (int x = 0; x < cw; ++x) {
            const int* s = &chroma_sums_[static_cast<std::size_t>(x) * 3];
            const double n = s[2] > 0 ? s[2] : 1;
            cb[static_cast<std::size_t>(cy) * cw + x] = clamp8(128 + static_cast<int>(std::lround(s[0] / n / 65536.0)));
            cr[static_cast<std::size_t>(cy) * cw + x] = clamp8(128 + static_cast<int>(std::lround(s[1] / n / 65536.0)));
        }
    }
    if (Result<void> w = writer_->write_frame_planes(planes_.data(), planes_.size()); !w) return w;
    ++frames_;
    return {};
}

Result<void> ScreenRecorder::close() {
    if (!writer_) return {};
    Result<void> r = writer_->close();
    writer_.reset();
    return r;
}

}  // namespace teleaid
