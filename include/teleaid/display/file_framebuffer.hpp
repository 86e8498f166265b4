// A framebuffer in a mmap'd regular file: the same drawing code as the real screen, for tests,
// the demo and recordings. The file holds `buffers` pictures one after another, each `height`
// rows of `line_length` bytes, raw pixels in the given format (no header). With two buffers,
// present() flips which half is "shown" (like a pan); with one, present() is a no-op.
#pragma once

#include <memory>
#include <string>

#include "teleaid/display/framebuffer.hpp"

namespace teleaid {

struct FileFramebufferParams {
    std::string path;
    int width = 1280;
    int height = 1024;
    PixelFormat format;
    int line_length = 0;  // bytes per row; 0: width · bytes_per_pixel
    int buffers = 2;      // 1 or 2
};

class FileFramebuffer final : public Framebuffer {
public:
    // Creates or opens the file and sizes it (existing contents of the right size are kept).
    // Errors name the file.
    static Result<std::unique_ptr<FileFramebuffer>> open(const FileFramebufferParams& params);
    ~FileFramebuffer() override;

    PixelView back_buffer() override { return buffer(back_); }
    PixelView shown_buffer() override { return buffer(buffers_ == 2 ? 1 - back_ : 0); }
    Result<void> present(RowSpan changed = {}) override;
    int back_index() const override { return back_; }
    int buffer_count() const override { return buffers_; }
    const std::string& name() const override { return path_; }

    PixelView buffer(int index);
    int line_length() const { return line_length_; }
    std::size_t size_bytes() const { return size_; }
    // Writes the mapping back to the file now (munmap does it too).
    Result<void> sync();

private:
    FileFramebuffer() = default;
    std::string path_;
    int fd_ = -1;
    std::uint8_t* map_ = nullptr;
    std::size_t size_ = 0;
    int line_length_ = 0;
    int buffers_ = 2;
    int back_ = 0;
};

}  // namespace teleaid
