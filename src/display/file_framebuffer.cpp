#include "teleaid/display/file_framebuffer.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "teleaid/image/frame.hpp"

namespace teleaid {
namespace {

constexpr char kMagic[] = "teleaid framebuffer 1\n";
constexpr std::size_t kMagicBytes = sizeof kMagic - 1;

// Whole writes at `offset`, retrying short writes and EINTR; false with errno set.
bool pwrite_all(int fd, const std::uint8_t* data, std::size_t size, std::size_t offset) {
    while (size > 0) {
        const ssize_t n = ::pwrite(fd, data, size, static_cast<off_t>(offset));
        if (n < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        data += n;
        size -= static_cast<std::size_t>(n);
        offset += static_cast<std::size_t>(n);
    }
    return true;
}

bool pread_all(int fd, std::uint8_t* data, std::size_t size, std::size_t offset) {
    while (size > 0) {
        const ssize_t n = ::pread(fd, data, size, static_cast<off_t>(offset));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        data += n;
        size -= static_cast<std::size_t>(n);
        offset += static_cast<std::size_t>(n);
    }
    return true;
}

std::array<std::uint8_t, FileFramebuffer::kTrailerBytes> make_trailer(int width, int height, int line_length,
                                                                      int buffers, const PixelFormat& format) {
    std::array<std::uint8_t, FileFramebuffer::kTrailerBytes> t{};
    std::snprintf(reinterpret_cast<char*>(t.data()), t.size(), "%s%dx%d line %d buffers %d bpp %d\n", kMagic, width,
                  height, line_length, buffers, format.bytes_per_pixel * 8);
    return t;
}

}  // namespace

bool FileFramebuffer::is_ours(int fd, std::size_t size) {
    if (size == 0) return true;
    if (size < kTrailerBytes) return false;
    std::uint8_t tail[kMagicBytes];
    return pread_all(fd, tail, kMagicBytes, size - kTrailerBytes) && std::memcmp(tail, kMagic, kMagicBytes) == 0;
}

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
    // O_NONBLOCK: a FIFO put in the file's place must not hang the open (it is refused below).
    fb->fd_ = ::open(p.path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY, 0644);
    if (fb->fd_ < 0) {
        if (errno == ELOOP)
            return make_error(p.path + ": is a symbolic link: refused as the framebuffer file (name the file itself)");
        return make_error(p.path + ": cannot open framebuffer file: " + std::strerror(errno));
    }
    struct stat st {};
    if (::fstat(fb->fd_, &st) != 0) return make_error(p.path + ": fstat: " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) return make_error(p.path + ": not a regular file: refused as the framebuffer file");
    const auto old_size = static_cast<std::size_t>(st.st_size);
    if (!is_ours(fb->fd_, old_size))
        return make_error(p.path + ": exists (" + std::to_string(old_size) +
                          " bytes) and is not a teleaid framebuffer file (it lacks the trailer): not overwritten; "
                          "remove it or set another [display] file");
    const auto trailer = make_trailer(p.width, p.height, line_length, p.buffers, p.format);
    fb->pixels_.assign(fb->size_, 0);
    if (old_size == fb->file_bytes()) {
        // Same geometry: keep the pictures (a restart shows the last screen until the first frame).
        std::array<std::uint8_t, kTrailerBytes> old_trailer{};
        if (pread_all(fb->fd_, old_trailer.data(), kTrailerBytes, fb->size_) && old_trailer == trailer)
            (void)pread_all(fb->fd_, fb->pixels_.data(), fb->size_, 0);
    }
    // Reserve every block now: a full filesystem is this error, not a failure later.
    if (const int err = ::posix_fallocate(fb->fd_, 0, static_cast<off_t>(fb->file_bytes())); err != 0)
        return make_error(p.path + ": cannot reserve " + std::to_string(fb->file_bytes()) +
                          " bytes for the framebuffer file: " + std::strerror(err));
    if (old_size > fb->file_bytes() && ::ftruncate(fb->fd_, static_cast<off_t>(fb->file_bytes())) != 0)
        return make_error(p.path + ": cannot size framebuffer file to " + std::to_string(fb->file_bytes()) +
                          " bytes: " + std::strerror(errno));
    if (!pwrite_all(fb->fd_, fb->pixels_.data(), fb->size_, 0) ||
        !pwrite_all(fb->fd_, trailer.data(), kTrailerBytes, fb->size_))
        return make_error(p.path + ": cannot write the framebuffer file: " + std::strerror(errno));
    return fb;
}

FileFramebuffer::~FileFramebuffer() {
    if (fd_ >= 0) ::close(fd_);
}

PixelView FileFramebuffer::buffer(int index) {
    return PixelView{pixels_.data() + static_cast<std::size_t>(index) * line_length_ * height_, width_, height_,
                     line_length_, format_};
}

Result<void> FileFramebuffer::write_rows(int buffer_index, int begin_row, int end_row) {
    const std::size_t offset =
        (static_cast<std::size_t>(buffer_index) * height_ + static_cast<std::size_t>(begin_row)) * line_length_;
    const std::size_t bytes = static_cast<std::size_t>(end_row - begin_row) * line_length_;
    if (!pwrite_all(fd_, pixels_.data() + offset, bytes, offset))
        return make_error(path_ + ": cannot write the framebuffer file: " + std::strerror(errno));
    return {};
}

Result<void> FileFramebuffer::present(RowSpan changed) {
    present_start_ns_ = monotonic_ns();
    Result<void> written;
    struct stat st {};
    const bool cut = ::fstat(fd_, &st) == 0 && static_cast<std::size_t>(st.st_size) < file_bytes();
    if (cut || rewrite_all_) {
        // Truncated by someone else (or an earlier write failed): the whole file again.
        if (cut) {
            ++repairs_;
            spdlog::warn("display: {} was cut to {} bytes by another process: written whole again", path_, st.st_size);
        }
        const auto trailer = make_trailer(width_, height_, line_length_, buffers_, format_);
        written =
            pwrite_all(fd_, pixels_.data(), size_, 0) && pwrite_all(fd_, trailer.data(), kTrailerBytes, size_)
                ? Result<void>()
                : Result<void>(make_error(path_ + ": cannot write the framebuffer file: " + std::strerror(errno)));
    } else {
        const int begin = std::max(0, changed.begin);
        const int end = std::min(height_, changed.end);
        if (begin < end) written = write_rows(back_, begin, end);
    }
    rewrite_all_ = !written.ok();
    if (buffers_ == 2) back_ = 1 - back_;
    ++presents_;
    shown_ns_ = monotonic_ns();
    return written;
}

Result<void> FileFramebuffer::sync() {
    if (::fdatasync(fd_) != 0) return make_error(path_ + ": fdatasync: " + std::strerror(errno));
    return {};
}

}  // namespace teleaid
