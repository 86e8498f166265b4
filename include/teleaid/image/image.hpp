// 8-bit luma images: a non-owning view (what every vision stage takes) and an owning buffer.
// Pixel (0, 0) is the top-left pixel and its centre is at coordinates (0, 0)
// (docs/DESIGN.md "Camera frame and pixels").
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace teleaid {

// A borrowed window into 8-bit pixels. `stride` is in bytes and may exceed `width`;
// every stage honours it. The view never owns or frees `data`.
struct ImageView {
    const std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride = 0;

    const std::uint8_t* row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * stride; }
    std::uint8_t at(int x, int y) const { return row(y)[x]; }
    bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
    // A sub-window; the caller keeps it inside the image.
    ImageView crop(int x, int y, int w, int h) const {
        return ImageView{data + static_cast<std::ptrdiff_t>(y) * stride + x, w, h, stride};
    }
};

// A writable view, for stages that produce images (renderer, drawing).
struct MutableImageView {
    std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride = 0;

    std::uint8_t* row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * stride; }
    operator ImageView() const { return ImageView{data, width, height, stride}; }  // NOLINT
};

// An owning, tightly packed (stride == width) 8-bit image.
class Image {
public:
    Image() = default;
    Image(int width, int height, std::uint8_t fill = 0)
        : width_(width),
          height_(height),
          pixels_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), fill) {}

    int width() const { return width_; }
    int height() const { return height_; }
    std::uint8_t* data() { return pixels_.data(); }
    const std::uint8_t* data() const { return pixels_.data(); }
    std::uint8_t& at(int x, int y) { return pixels_[static_cast<std::size_t>(y) * width_ + x]; }
    std::uint8_t at(int x, int y) const { return pixels_[static_cast<std::size_t>(y) * width_ + x]; }

    ImageView view() const { return ImageView{pixels_.data(), width_, height_, width_}; }
    MutableImageView mutable_view() { return MutableImageView{pixels_.data(), width_, height_, width_}; }

private:
    int width_ = 0;
    int height_ = 0;
    std::vector<std::uint8_t> pixels_;
};

}  // namespace teleaid
