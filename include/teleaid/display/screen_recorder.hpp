// The composed screen for people and files: PNG snapshots (libpng) and a YUV4MPEG2 4:2:0
// recording (`teleaid replay --out OUT.y4m`), both read back from a framebuffer's pixels in
// whatever format it has.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "teleaid/display/framebuffer.hpp"
#include "teleaid/image/rgb_image.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// The screen decoded to 8-bit RGB into `out` (resized only when the size changes).
void read_screen(const PixelView& screen, RgbImage& out);
// read_screen + write_png (atomic). Errors name the file.
Result<void> write_screen_png(const std::string& path, const PixelView& screen);

// Writes the composed screen as a Y4M sequence, `C420jpeg` (full-range BT.601 as JFIF, chroma
// averaged over 2×2 pixels; odd sizes round the chroma planes up), through the one Y4M writer
// (image/y4m.hpp). Buffers are allocated at create(); write() allocates nothing. One writer
// per thread.
class ScreenRecorder {
public:
    static Result<std::unique_ptr<ScreenRecorder>> create_y4m(const std::string& path, int width, int height,
                                                              int fps_num, int fps_den);
    ~ScreenRecorder();
    ScreenRecorder(const ScreenRecorder&) = delete;
    ScreenRecorder& operator=(const ScreenRecorder&) = delete;

    // The screen must have the size given to create_y4m().
    Result<void> write(const PixelView& screen);
    Result<void> close();
    int frames() const { return frames_; }

private:
    ScreenRecorder() = default;
    std::unique_ptr<Y4mWriter> writer_;
    std::string path_;
    int width_ = 0;
    int height_ = 0;
    int frames_ = 0;
    std::vector<std::uint8_t> planes_;  // Y, then Cb, then Cr
    std::vector<int> chroma_sums_;      // per chroma sample: Cb sum, Cr sum, count
};

}  // namespace teleaid
