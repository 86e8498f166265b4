// The scene camera's colour pictures (issue 12): a view of Y'CbCr in any of the layouts a camera
// or a recording gives (planar I420, V4L2's NV12 and YUYV), and an owned planar 4:2:0 picture
// (I420: what Y4M's 4:2:0 colour spaces store; chroma planes ceil(w/2) × ceil(h/2)).
#pragma once

#include <cstdint>
#include <vector>

#include "teleaid/image/draw.hpp"
#include "teleaid/image/image.hpp"

namespace teleaid {

// Sample (x, y)'s luma is y[y * y_stride + x * y_step]; its chroma, shared by two columns in
// every layout, cb[(y >> c_row_shift) * c_stride + (x / 2) * c_step] (cr likewise). No chroma
// (cb null): a grey picture.
//   I420 (Y4M 4:2:0, YU12): y_step 1, c_step 1, c_row_shift 1, three planes
//   NV12:                   y_step 1, c_step 2, c_row_shift 1, cr = cb + 1 (one interleaved plane)
//   YUYV (Y0 U Y1 V):       y_step 2, c_step 4, c_row_shift 0, cb = y + 1, cr = y + 3
struct YCbCrView {
    const std::uint8_t* y = nullptr;
    const std::uint8_t* cb = nullptr;
    const std::uint8_t* cr = nullptr;
    int width = 0;
    int height = 0;
    int y_stride = 0;     // bytes from one row to the next
    int c_stride = 0;     // of the chroma rows
    int y_step = 1;       // bytes from one luma sample to the next in a row
    int c_step = 1;       // bytes from one chroma sample to the next in a row
    int c_row_shift = 1;  // chroma row of luma row r: r >> c_row_shift (1: 4:2:0, 0: 4:2:2)
    bool empty() const { return y == nullptr || width <= 0 || height <= 0; }
    bool grey() const { return cb == nullptr || cr == nullptr; }

    static YCbCrView i420(const std::uint8_t* y, const std::uint8_t* cb, const std::uint8_t* cr, int width, int height,
                          int y_stride, int c_stride) {
        return YCbCrView{y, cb, cr, width, height, y_stride, c_stride, 1, 1, 1};
    }
    // One luma plane, then the interleaved CbCr plane of the same stride.
    static YCbCrView nv12(const std::uint8_t* y, const std::uint8_t* cbcr, int width, int height, int stride) {
        return YCbCrView{y, cbcr, cbcr + 1, width, height, stride, stride, 1, 2, 1};
    }
    static YCbCrView yuyv(const std::uint8_t* pixels, int width, int height, int stride) {
        return YCbCrView{pixels, pixels + 1, pixels + 3, width, height, stride, stride, 2, 4, 0};
    }
    static YCbCrView mono(const std::uint8_t* y, int width, int height, int stride) {
        return YCbCrView{y, nullptr, nullptr, width, height, stride, 0, 1, 1, 1};
    }

    // The colour of sample (x, y), full-range BT.601 (what every layout above carries here).
    Rgb rgb_at(int x, int row) const;
};

// Full-range BT.601 (JPEG; Y4M's 420jpeg) Y'CbCr → RGB, in 16.16 fixed point.
inline Rgb rgb_from_ycbcr(int y, int cb, int cr) {
    cb -= 128;
    cr -= 128;
    const auto clamp = [](int v) { return static_cast<std::uint8_t>(v < 0 ? 0 : v > 255 ? 255 : v); };
    return Rgb{clamp(y + ((91881 * cr + 32768) >> 16)), clamp(y - ((22554 * cb + 46802 * cr - 32768) >> 16)),
               clamp(y + ((116130 * cb + 32768) >> 16))};
}

inline Rgb YCbCrView::rgb_at(int x, int row) const {
    const int luma = y[static_cast<std::ptrdiff_t>(row) * y_stride + static_cast<std::ptrdiff_t>(x) * y_step];
    if (grey())
        return Rgb{static_cast<std::uint8_t>(luma), static_cast<std::uint8_t>(luma), static_cast<std::uint8_t>(luma)};
    const std::ptrdiff_t c =
        static_cast<std::ptrdiff_t>(row >> c_row_shift) * c_stride + static_cast<std::ptrdiff_t>(x / 2) * c_step;
    return rgb_from_ycbcr(luma, cb[c], cr[c]);
}

// Owns the three planes, packed (luma, then Cb, then Cr: Y4M's frame layout after "FRAME\n").
class Yuv420Image {
public:
    Yuv420Image() = default;
    Yuv420Image(int width, int height)
        : width_(width),
          height_(height),
          planes_(static_cast<std::size_t>(width) * height + 2 * chroma_size(width, height)) {}
    int width() const { return width_; }
    int height() const { return height_; }
    MutableImageView luma() { return MutableImageView{planes_.data(), width_, height_, width_}; }
    std::uint8_t* chroma() { return planes_.data() + static_cast<std::size_t>(width_) * height_; }
    YCbCrView view() const {
        const std::uint8_t* c = planes_.data() + static_cast<std::size_t>(width_) * height_;
        return YCbCrView::i420(planes_.data(), c, c + chroma_size(width_, height_), width_, height_, width_,
                               (width_ + 1) / 2);
    }
    static std::size_t chroma_size(int w, int h) {
        return static_cast<std::size_t>((w + 1) / 2) * static_cast<std::size_t>((h + 1) / 2);
    }

private:
    int width_ = 0;
    int height_ = 0;
    std::vector<std::uint8_t> planes_;
};

}  // namespace teleaid
