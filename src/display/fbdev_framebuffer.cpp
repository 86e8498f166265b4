// Linux fbdev (Documentation/fb/api.rst): packed-pixel true-colour modes, double buffering by
// panning where the driver allows, a shadow buffer and row copies where it does not.
#include "teleaid/display/fbdev_framebuffer.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "teleaid/image/frame.hpp"

namespace teleaid {

namespace {

std::string device_error(const std::string& device, const char* what) {
    return device + ": " + what + ": " + std::strerror(errno);
}

PixelFormat format_from_var(const fb_var_screeninfo& v) {
    PixelFormat f;
    f.bytes_per_pixel = static_cast<int>(v.bits_per_pixel / 8);
    f.red = {static_cast<int>(v.red.offset), static_cast<int>(v.red.length)};
    f.green = {static_cast<int>(v.green.offset), static_cast<int>(v.green.length)};
    f.blue = {static_cast<int>(v.blue.offset), static_cast<int>(v.blue.length)};
    f.transp = {static_cast<int>(v.transp.offset), static_cast<int>(v.transp.length)};
    return f;
}

}  // namespace

Result<std::unique_ptr<FbdevFramebuffer>> FbdevFramebuffer::open(const std::string& device,
                                                                 const FbdevOptions& options) {
    std::unique_ptr<FbdevFramebuffer> fb(new FbdevFramebuffer());
    fb->device_ = device;
    fb->options_ = options;
    fb->fd_ = ::open(device.c_str(), O_RDWR | O_CLOEXEC);
    if (fb->fd_ < 0) return make_error(device_error(device, "cannot open framebuffer"));

    fb_var_screeninfo var{};
    fb_fix_screeninfo fix{};
    if (::ioctl(fb->fd_, FBIOGET_VSCREENINFO, &var) != 0)
        return make_error(device_error(device, "FBIOGET_VSCREENINFO"));
    if (::ioctl(fb->fd_, FBIOGET_FSCREENINFO, &fix) != 0)
        return make_error(device_error(device, "FBIOGET_FSCREENINFO"));
    fb->original_var_ = var;
    if (fix.type != FB_TYPE_PACKED_PIXELS || (fix.visual != FB_VISUAL_TRUECOLOR && fix.visual != FB_VISUAL_DIRECTCOLOR))
        return make_error(device + ": not a packed-pixel true-colour framebuffer (type " + std::to_string(fix.type) +
                          ", visual " + std::to_string(fix.visual) + ")");

    // Two screens' worth of virtual height, the hidden one drawn and then panned to.
    if (options.double_buffer && fix.ypanstep != 0) {
        fb_var_screeninfo want = var;
        want.yres_virtual = 2 * var.yres;
        want.xres_virtual = var.xres;
        want.xoffset = 0;
        want.yoffset = 0;
        want.activate = FB_ACTIVATE_NOW;
        if (var.yres_virtual >= 2 * var.yres || ::ioctl(fb->fd_, FBIOPUT_VSCREENINFO, &want) == 0) {
            fb->mode_changed_ = var.yres_virtual < 2 * var.yres;
        } else {
            spdlog::info("display: {}: cannot set yres_virtual = {} ({}); drawing off screen and copying", device,
                         2 * var.yres, std::strerror(errno));
        }
        // Drivers change what they like: read everything back.
        if (::ioctl(fb->fd_, FBIOGET_VSCREENINFO, &var) != 0)
            return make_error(device_error(device, "FBIOGET_VSCREENINFO"));
        if (::ioctl(fb->fd_, FBIOGET_FSCREENINFO, &fix) != 0)
            return make_error(device_error(device, "FBIOGET_FSCREENINFO"));
        fb->double_buffered_ = var.yres_virtual >= 2 * var.yres &&
                               static_cast<std::size_t>(fix.line_length) * 2 * var.yres <= fix.smem_len;
    }
    fb->width_ = static_cast<int>(var.xres);
    fb->height_ = static_cast<int>(var.yres);
    fb->line_length_ = static_cast<int>(fix.line_length);
    fb->format_ = format_from_var(var);
    if (auto ok = check_pixel_format(fb->format_); !ok)
        return make_error(device + ": unsupported pixel format: " + ok.message());
    if (fb->line_length_ < fb->width_ * fb->format_.bytes_per_pixel)
        return make_error(device + ": line_length " + std::to_string(fb->line_length_) + " shorter than a row");

    fb->map_size_ = fix.smem_len;
    fb->visible_offset_ = fb->double_buffered_ ? 0 : static_cast<std::size_t>(var.yoffset) * fb->line_length_;
    const std::size_t needed =
        fb->visible_offset_ + static_cast<std::size_t>(fb->line_length_) * fb->height_ * (fb->double_buffered_ ? 2 : 1);
    if (fb->map_size_ < needed)
        return make_error(device + ": framebuffer memory " + std::to_string(fb->map_size_) + " bytes, need " +
                          std::to_string(needed));
    void* m = ::mmap(nullptr, fb->map_size_, PROT_READ | PROT_WRITE, MAP_SHARED, fb->fd_, 0);
    if (m == MAP_FAILED) return make_error(device_error(device, "mmap"));
    fb->map_ = static_cast<std::uint8_t*>(m);

    // Keep what the console showed, to give it back on close.
    if (options.restore_on_close) {
        const std::size_t offset = static_cast<std::size_t>(fb->original_var_.yoffset) * fb->line_length_;
        const std::size_t bytes = static_cast<std::size_t>(fb->line_length_) * fb->height_;
        if (offset + bytes <= fb->map_size_) fb->saved_contents_.assign(fb->map_ + offset, fb->map_ + offset + bytes);
    }
    if (fb->double_buffered_) {
        // Show the first half now; draw into the second.
        fb_var_screeninfo pan = var;
        pan.xoffset = 0;
        pan.yoffset = 0;
        if (::ioctl(fb->fd_, FBIOPAN_DISPLAY, &pan) != 0) {
            spdlog::info("display: {}: FBIOPAN_DISPLAY: {}; drawing off screen and copying", device,
                         std::strerror(errno));
            fb->double_buffered_ = false;
        }
        fb->back_ = 1;
    }
    if (!fb->double_buffered_) {
        fb->shadow_.assign(static_cast<std::size_t>(fb->line_length_) * fb->height_, 0);
        std::memcpy(fb->shadow_.data(), fb->map_ + fb->visible_offset_, fb->shadow_.size());
    }
    if (options.wait_for_vsync) {
        std::uint32_t crtc = 0;
        fb->vsync_supported_ = ::ioctl(fb->fd_, FBIO_WAITFORVSYNC, &crtc) == 0;
        if (!fb->vsync_supported_)
            spdlog::info("display: {}: no FBIO_WAITFORVSYNC ({}); presenting without waiting for vertical blank",
                         device, std::strerror(errno));
    }
    spdlog::info("display: {}: {}x{} {} ({} bpp, line {} bytes), {}", device, fb->width_, fb->height_,
                 pixel_format_name(fb->format_), 8 * fb->format_.bytes_per_pixel, fb->line_length_,
                 fb->double_buffered_ ? "double buffered by panning" : "single buffer, off-screen composition");
    return fb;
}

FbdevFramebuffer::~FbdevFramebuffer() {
    if (fd_ >= 0 && options_.restore_on_close) {
        if (mode_changed_) {
            fb_var_screeninfo v = original_var_;
            v.activate = FB_ACTIVATE_NOW;
            if (::ioctl(fd_, FBIOPUT_VSCREENINFO, &v) != 0)
                spdlog::error("display: {}: restoring the original mode: {}", device_, std::strerror(errno));
        }
        fb_var_screeninfo pan = original_var_;
        if (::ioctl(fd_, FBIOPAN_DISPLAY, &pan) != 0 && double_buffered_)
            spdlog::error("display: {}: restoring the original pan: {}", device_, std::strerror(errno));
        const std::size_t offset = static_cast<std::size_t>(original_var_.yoffset) * line_length_;
        if (map_ && !saved_contents_.empty() && offset + saved_contents_.size() <= map_size_)
            std::memcpy(map_ + offset, saved_contents_.data(), saved_contents_.size());
    }
    if (map_) ::munmap(map_, map_size_);
    if (fd_ >= 0) ::close(fd_);
}

PixelView FbdevFramebuffer::screen_half(int index) const {
    return PixelView{map_ + static_cast<std::size_t>(index) * line_length_ * height_, width_, height_, line_length_,
                     format_};
}

PixelView FbdevFramebuffer::back_buffer() {
    if (double_buffered_) return screen_half(back_);
    return PixelView{shadow_.data(), width_, height_, line_length_, format_};
}

PixelView FbdevFramebuffer::shown_buffer() {
    if (double_buffered_) return screen_half(1 - back_);
    return PixelView{shadow_.data(), width_, height_, line_length_, format_};
}

Result<void> FbdevFramebuffer::present(RowSpan changed) {
    present_start_ns_ = monotonic_ns();
    if (double_buffered_) {
        fb_var_screeninfo pan{};
        if (::ioctl(fd_, FBIOGET_VSCREENINFO, &pan) != 0)
            return make_error(device_error(device_, "FBIOGET_VSCREENINFO"));
        pan.xoffset = 0;
        pan.yoffset = static_cast<std::uint32_t>(back_ * height_);
        if (::ioctl(fd_, FBIOPAN_DISPLAY, &pan) != 0) return make_error(device_error(device_, "FBIOPAN_DISPLAY"));
        // After the wait the old front half is off the screen and safe to draw into.
        if (vsync_supported_) {
            std::uint32_t crtc = 0;
            if (::ioctl(fd_, FBIO_WAITFORVSYNC, &crtc) != 0)
                return make_error(device_error(device_, "FBIO_WAITFORVSYNC"));
        }
        back_ = 1 - back_;
    } else {
        // Copy whole composed rows, after vertical blank where it can be waited for: the screen
        // never shows the video of a row without its overlay.
        if (vsync_supported_) {
            std::uint32_t crtc = 0;
            if (::ioctl(fd_, FBIO_WAITFORVSYNC, &crtc) != 0)
                return make_error(device_error(device_, "FBIO_WAITFORVSYNC"));
        }
        const int y0 = std::clamp(changed.begin, 0, height_), y1 = std::clamp(changed.end, 0, height_);
        if (y1 > y0)
            std::memcpy(map_ + visible_offset_ + static_cast<std::size_t>(y0) * line_length_,
                        shadow_.data() + static_cast<std::size_t>(y0) * line_length_,
                        static_cast<std::size_t>(y1 - y0) * line_length_);
    }
    ++presents_;
    shown_ns_ = monotonic_ns();
    return {};
}

}  // namespace teleaid
