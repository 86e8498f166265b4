// make_framebuffer: the one place that turns [display] into a concrete framebuffer. In the
// device library because it can open /dev/fbN.
#include "teleaid/devices/make_framebuffer.hpp"

#include "teleaid/display/fbdev_framebuffer.hpp"
#include "teleaid/display/file_framebuffer.hpp"

namespace teleaid {

Result<std::unique_ptr<Framebuffer>> make_framebuffer(const DisplayParams& params) {
    if (params.kind == DisplayParams::Kind::fbdev) {
        FbdevOptions options;
        options.double_buffer = params.double_buffer;
        options.wait_for_vsync = params.vsync;
        auto fb = FbdevFramebuffer::open(params.device, options);
        if (!fb) return fb.error();
        return std::unique_ptr<Framebuffer>(std::move(fb).value());
    }
    auto format = parse_pixel_format(params.file_format);
    if (!format) return make_error(params.file + ": " + format.message());
    FileFramebufferParams p;
    p.path = params.file;
    p.width = params.file_width;
    p.height = params.file_height;
    p.format = *format;
    p.line_length = params.file_line_length;
    p.buffers = params.double_buffer ? 2 : 1;
    auto fb = FileFramebuffer::open(p);
    if (!fb) return fb.error();
    return std::unique_ptr<Framebuffer>(std::move(fb).value());
}

}  // namespace teleaid
