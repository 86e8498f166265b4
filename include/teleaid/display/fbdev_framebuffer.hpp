// The real screen: a Linux framebuffer device (/dev/fbN).
//
// open() reads the fixed and variable screen info, asks for yres_virtual = 2 · yres to draw into
// the hidden half and pan to it (FBIOPAN_DISPLAY), reads the mode back (drivers change the
// bitfields and line_length), mmaps the memory and saves what is on the screen. Where the
// driver cannot pan, it draws into an off-screen shadow and copies the changed rows at
// present(), so the overlay never appears half drawn. FBIO_WAITFORVSYNC is used where the
// driver has it. The destructor restores the original mode, pan and screen contents.
// Every error names the device and says what failed with strerror.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <linux/fb.h>

#include "teleaid/display/framebuffer.hpp"

namespace teleaid {

struct FbdevOptions {
    bool double_buffer = true;     // try yres_virtual = 2 · yres and panning
    bool wait_for_vsync = true;    // FBIO_WAITFORVSYNC after each present, where supported
    bool restore_on_close = true;  // mode, pan and screen contents back on destruction
};

class FbdevFramebuffer final : public Framebuffer {
public:
    static Result<std::unique_ptr<FbdevFramebuffer>> open(const std::string& device, const FbdevOptions& options = {});
    ~FbdevFramebuffer() override;

    PixelView back_buffer() override;
    PixelView shown_buffer() override;
    Result<void> present(RowSpan changed = {}) override;
    int back_index() const override { return double_buffered_ ? back_ : 0; }
    int buffer_count() const override { return double_buffered_ ? 2 : 1; }
    const std::string& name() const override { return device_; }

    bool double_buffered() const { return double_buffered_; }
    bool has_vsync() const { return vsync_supported_; }
    int line_length() const { return line_length_; }

private:
    FbdevFramebuffer() = default;
    PixelView screen_half(int index) const;

    std::string device_;
    FbdevOptions options_;
    int fd_ = -1;
    std::uint8_t* map_ = nullptr;
    std::size_t map_size_ = 0;
    std::size_t visible_offset_ = 0;  // single buffer: where the shown screen starts in memory
    int line_length_ = 0;
    bool double_buffered_ = false;
    bool vsync_supported_ = false;
    int back_ = 1;  // with two buffers: the half not on screen
    fb_var_screeninfo original_var_{};
    bool mode_changed_ = false;
    std::vector<std::uint8_t> shadow_;          // single buffer: the picture composed off screen
    std::vector<std::uint8_t> saved_contents_;  // what was on screen at open()
};

}  // namespace teleaid
