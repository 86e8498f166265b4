// A framebuffer kept in a regular file: the same drawing code as the real screen, for tests,
// the demo and recordings. The file holds `buffers` pictures one after another, each `height`
// rows of `line_length` bytes, raw pixels in the given format, then a 64-byte trailer that
// marks the file as teleaid's ("teleaid framebuffer" and the geometry). With two buffers,
// present() flips which half is "shown" (like a pan); with one, it only writes the picture.
//
// The pictures are drawn in memory and written to the file by present() (the rows that
// changed): the file is never mapped, so another process truncating it or a full filesystem
// is an error from present(), never a SIGBUS. open() reserves the file's blocks up front
// (posix_fallocate), refuses symlinks (O_NOFOLLOW), anything but a regular file, and an
// existing file that is not one of ours: "ours" is empty, or ends with the trailer.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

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
    // Creates or opens the file and sizes it (the pictures of a file of the same geometry are
    // kept). Errors name the file.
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
    std::size_t size_bytes() const { return size_; }  // the pictures
    std::size_t file_bytes() const { return size_ + kTrailerBytes; }
    // Flushes the file to its storage (fdatasync).
    Result<void> sync();
    // Times the file was found shorter than it should be (another process truncated it) and
    // was written whole again.
    std::uint64_t repairs() const { return repairs_; }

    static constexpr std::size_t kTrailerBytes = 64;
    // Whether the open descriptor `fd` of `size` bytes ends with the trailer (or is empty).
    static bool is_ours(int fd, std::size_t size);

private:
    FileFramebuffer() = default;
    std::string path_;
    Result<void> write_rows(int buffer_index, int begin_row, int end_row);

    int fd_ = -1;
    std::vector<std::uint8_t> pixels_;  // the pictures, as in the file
    std::size_t size_ = 0;
    std::uint64_t repairs_ = 0;
    bool rewrite_all_ = false;  // the last write failed: the next present() writes everything
    int line_length_ = 0;
    int buffers_ = 2;
    int back_ = 0;
};

}  // namespace teleaid
