#include "teleaid/display/file_framebuffer.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "teleaid/image/frame.hpp"

namespace teleaid {

Result<std::unique_ptr<FileFramebuffer>> FileFramebuffer::open(const FileFramebufferParams& p) {
    if (auto ok = check_pixel_format(p.format); !ok) return make_error(p.path + ": " + ok.message());
    if (p.width < 1 || p.height < 1 || p.width > 16384 || p.height > 16384)
        return make_error(p.path + ": framebuffer size " + std::to_string(p.width) + "x" + std::to_string(p.height) +
                          " out of range");
    if (p.buffers != 1 && p.buffers != 2)
        return make_error(p.path + ": buffers must be 1 or 2, got " + std::to_string(p.buffers));
    const int packed = p.width * p.format.bytes_per_pixel;
    const int line_length = p.line_length == 0 ? packed : p.line_length;
    if (line_length < packed)
        return make_error(p.path + ": line_length " + std::to_string(line_length) + " is shorter than a row (" +
                          std::to_string(packed) + " bytes)");

    std::unique_ptr<FileFramebuffer> fb(new FileFramebuffer());
    fb->path_ = p.path;
    fb->width_ = p.width;
    fb->height_ = p.height;
    fb->format_ = p.format;
    fb->line_length_ = line_length;
    fb->buffers_ = p.buffers;
    fb->size_ = static_cast<std::size_t>(line_length) * static_cast<std::size_t>(p.height) * p.buffers;
    fb->fd_ = ::open(p.path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fb->fd_ < 0) return make_error(p.path + ": cannot open framebuffer file: " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fb->fd_, &st) != 0) return make_error(p.path + ": fstat: " + std::strerror(errno));
    if (static_cast<std::size_t>(st.st_size) != fb->size_ && ::ftruncate(fb->fd_, static_cast<off_t>(fb->size_)) != 0)
        return make_error(p.path + ": cannot size framebuffer file to " + std::to_string(fb->size_) +
                          " bytes: " + std::strerror(errno));
    void* m = ::mmap(nullptr, fb->size_, PROT_READ | PROT_WRITE, MAP_SHARED, fb->fd_, 0);
    if (m == MAP_FAILED) return make_error(p.path + ": mmap: " + std::strerror(errno));
    fb->map_ = static_cast<std::uint8_t*>(m);
    return fb;
}

FileFramebuffer::~FileFramebuffer() {
    if (map_) ::munmap(map_, size_);
    if (fd_ >= 0) ::close(fd_);
}

PixelView FileFramebuffer::buffer(int index) {
    return PixelView{map_ + static_cast<std::size_t>(index) * line_length_ * height_, width_, height_, line_length_,
                     format_};
}

Result<void> FileFramebuffer::present(RowSpan) {
    present_start_ns_ = monotonic_ns();
    if (buffers_ == 2) back_ = 1 - back_;
    ++presents_;
    shown_ns_ = monotonic_ns();
    return {};
}

Result<void> FileFramebuffer::sync() {
    if (::msync(map_, size_, MS_SYNC) != 0) return make_error(path_ + ": msync: " + std::strerror(errno));
    return {};
}

}  // namespace teleaid
