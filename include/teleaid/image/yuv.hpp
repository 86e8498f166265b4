// A colour picture in planar Y'CbCr 4:2:0 (I420: what Y4M's 4:2:0 colour spaces store): the
// scene camera's frames (issue 12). Chroma planes are ceil(w/2) × ceil(h/2).
#pragma once

#include <cstdint>
#include <vector>

#include "teleaid/image/draw.hpp"
#include "teleaid/image/image.hpp"

namespace teleaid {

struct Yuv420View {
    const std::uint8_t* y = nullptr;
    const std::uint8_t* cb = nullptr;
    const std::uint8_t* cr = nullptr;
    int width = 0;
    int height = 0;
    int y_stride = 0;  // bytes from one row to the next
    int c_stride = 0;  // of the chroma planes
    bool empty() const { return y == nullptr || width <= 0 || height <= 0; }
};

// Full-range BT.601 (JPEG; Y4M's 420jpeg) Y'CbCr → RGB, in 16.16 fixed point.
inline Rgb rgb_from_ycbcr(int y, int cb, int cr) {
    cb -= 128;
    cr -= 128;
    const auto clamp = [](int v) { return static_cast<std::uint8_t>(v < 0 ? 0 : v > 255 ? 255 : v); };
    return Rgb{clamp(y + ((91881 * cr + 32768) >> 16)), clamp(y - ((22554 * cb + 46802 * cr - 32768) >> 16)),
               clamp(y + ((116130 * cb + 32768) >> 16))};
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
    Yuv420View view() const {
        const std::uint8_t* c = planes_.data() + static_cast<std::size_t>(width_) * height_;
        return Yuv420View{planes_.data(), c, c + chroma_size(width_, height_), width_, height_, width_, (width_ + 1) / 2};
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
