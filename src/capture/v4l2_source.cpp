// V4L2 capture through libv4l2 (v4l2_source.hpp). The device is opened with open(2) and
// checked with a plain VIDIOC_QUERYCAP first, so that a missing device, a regular file or a
// non-V4L2 node gets our message rather than libv4l2's; then v4l2_fd_open() hands it to
// libv4l2, and every later call goes through v4l2_ioctl/v4l2_mmap so its format conversion
// works when it is needed. Without libv4l2 (use_libv4l2 false: libcamerify's layer sees only
// the program's own open/ioctl/mmap, and libv4l2 makes its calls with syscall(2)) the same
// steps go straight to the kernel, native formats only.
#include "teleaid/capture/v4l2_source.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include <libv4l2.h>
#include <linux/videodev2.h>
#include <spdlog/spdlog.h>

namespace teleaid {
namespace {

std::string fourcc_name(std::uint32_t f) {
    std::string s;
    for (int i = 0; i < 4; ++i) {
        const char c = static_cast<char>((f >> (8 * i)) & 0xff);
        s += (c >= 32 && c < 127) ? c : '?';
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}

std::uint32_t fourcc_of(const std::string& name) {
    if (name.size() != 4) return 0;
    return v4l2_fourcc(name[0], name[1], name[2], name[3]);
}

// ioctl through libv4l2, or straight to the kernel (`direct`), retried on EINTR.
int xioctl(bool direct, int fd, unsigned long request, void* arg) {
    int r;
    do r = direct ? ::ioctl(fd, request, arg) : v4l2_ioctl(fd, request, arg);
    while (r < 0 && errno == EINTR);
    return r;
}

struct FormatOffer {
    std::uint32_t fourcc;
    bool emulated;  // provided by libv4l2's conversion
};

}  // namespace

V4l2Source::V4l2Source(V4l2SourceOptions options) : options_(std::move(options)) {}

V4l2Source::~V4l2Source() { stop(); }

Error V4l2Source::device_error(const std::string& what, int err) const {
    return make_error("camera " + options_.device + ": " + what + ": " + std::strerror(err));
}

Result<void> V4l2Source::start() {
    stop();
    Result<void> r = open_and_configure();
    if (!r) close_device();
    return r;
}

Result<void> V4l2Source::open_and_configure() {
    if (Result<void> r = open_device(); !r) return r;
    auto want = choose_format();
    if (!want) return want.error();
    if (Result<void> r = set_format(*want); !r) return r;
    request_frame_rate();
    apply_controls();
    if (Result<void> r = map_buffers(); !r) return r;
    return start_streaming();
}

// The device node checked (a character device), opened, asked what it is (a streaming video
// capture device) and handed to libv4l2.
Result<void> V4l2Source::open_device() {
    const std::string& dev = options_.device;
    struct stat st {};
    if (::stat(dev.c_str(), &st) != 0) {
        const int err = errno;
        if (err == ENOENT) return make_error("camera " + dev + ": no such device (is the camera plugged in?)");
        return device_error("cannot stat", err);
    }
    if (!S_ISCHR(st.st_mode)) {
        const char* what = S_ISREG(st.st_mode)   ? "a regular file"
                           : S_ISDIR(st.st_mode) ? "a directory"
                                                 : "not a device node";
        return make_error("camera " + dev + ": is " + std::string(what) + ", not a V4L2 capture device");
    }
    const int fd = ::open(dev.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        const int err = errno;
        if (err == EACCES || err == EPERM)
            return make_error("camera " + dev +
                              ": permission denied (add the user to the 'video' group, or check "
                              "the udev rule): " +
                              std::strerror(err));
        if (err == EBUSY) return make_error("camera " + dev + ": busy (another program is using it)");
        return device_error("cannot open", err);
    }
    v4l2_capability cap{};
    int r;
    do r = ::ioctl(fd, VIDIOC_QUERYCAP, &cap);
    while (r < 0 && errno == EINTR);
    if (r < 0) {
        const int err = errno;
        ::close(fd);
        if (err == ENOTTY || err == EINVAL)
            return make_error("camera " + dev + ": not a V4L2 device (VIDIOC_QUERYCAP: " + std::strerror(err) + ")");
        return device_error("VIDIOC_QUERYCAP", err);
    }
    const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    card_ = reinterpret_cast<const char*>(cap.card);
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
        ::close(fd);
        if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE)
            return make_error("camera " + dev + " (" + card_ + "): multi-planar capture only, which is not supported");
        return make_error("camera " + dev + " (" + card_ + "): not a video capture device");
    }
    if (!(caps & V4L2_CAP_STREAMING)) {
        ::close(fd);
        return make_error("camera " + dev + " (" + card_ + "): does not support streaming I/O");
    }
    direct_ = !options_.use_libv4l2;
    if (direct_) {
        fd_ = fd;
        return {};
    }
    fd_ = v4l2_fd_open(fd, 0);
    if (fd_ < 0) {
        const int err = errno;
        ::close(fd);
        return device_error("libv4l2 cannot take the device (v4l2_fd_open)", err);
    }
    return {};
}

// The pixel format to ask for: options_.pixel_format, or for "auto" GREY, NV12, YUYV natively,
// else YU12 converted by libv4l2. Sets converted_.
Result<std::uint32_t> V4l2Source::choose_format() {
    const std::string& dev = options_.device;
    // The formats on offer, native and converted.
    std::vector<FormatOffer> offers;
    for (std::uint32_t i = 0;; ++i) {
        v4l2_fmtdesc d{};
        d.index = i;
        d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(direct_, fd_, VIDIOC_ENUM_FMT, &d) < 0) break;
        offers.push_back({d.pixelformat, (d.flags & V4L2_FMT_FLAG_EMULATED) != 0});
    }
    auto offered = [&](std::uint32_t f, bool native_only) {
        for (const FormatOffer& o : offers)
            if (o.fourcc == f && (!native_only || !o.emulated)) return true;
        return false;
    };
    auto offer_list = [&] {
        std::string s;
        for (const FormatOffer& o : offers) {
            if (o.emulated) continue;
            if (!s.empty()) s += ", ";
            s += fourcc_name(o.fourcc);
        }
        return s.empty() ? std::string("none") : s;
    };
    std::uint32_t want = 0;
    if (options_.pixel_format == "auto") {
        // The scene camera is shown in colour: its colour formats first.
        const std::uint32_t luma_first[] = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_YUYV};
        const std::uint32_t colour_first[] = {V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_GREY};
        for (const std::uint32_t f : options_.prefer_colour ? colour_first : luma_first)
            if (!want && offered(f, true)) want = f;
        if (!want && offered(V4L2_PIX_FMT_YUV420, false)) want = V4L2_PIX_FMT_YUV420;
        if (!want)
            return make_error("camera " + dev + " (" + card_ + "): no pixel format teleaid can read (it offers " +
                              offer_list() +
                              (direct_ ? "; captured without libv4l2, nothing is converted)"
                                       : "; libv4l2 converts none of them to YU12)"));
    } else {
        want = fourcc_of(options_.pixel_format);
        const bool native_only = want != V4L2_PIX_FMT_YUV420;
        if (!want || !offered(want, native_only))
            return make_error("camera " + dev + " (" + card_ + "): pixel format " + options_.pixel_format + " is not " +
                              (native_only ? "offered natively" : "available, even through libv4l2") + " (it offers " +
                              offer_list() + "; try source.pixel_format = \"auto\")");
    }
    converted_ = !offered(want, true);
    return want;
}

// VIDIOC_S_FMT at [camera] width × height; the driver must give exactly that.
Result<void> V4l2Source::set_format(std::uint32_t want) {
    const std::string& dev = options_.device;
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = static_cast<std::uint32_t>(options_.width);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(options_.height);
    fmt.fmt.pix.pixelformat = want;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(direct_, fd_, VIDIOC_S_FMT, &fmt) < 0) return device_error("VIDIOC_S_FMT " + fourcc_name(want), errno);
    if (fmt.fmt.pix.pixelformat != want)
        return make_error("camera " + dev + " (" + card_ + "): asked for " + fourcc_name(want) + ", the driver gives " +
                          fourcc_name(fmt.fmt.pix.pixelformat));
    if (static_cast<int>(fmt.fmt.pix.width) != options_.width ||
        static_cast<int>(fmt.fmt.pix.height) != options_.height)
        return make_error("camera " + dev + " (" + card_ + "): delivers " + std::to_string(fmt.fmt.pix.width) + "x" +
                          std::to_string(fmt.fmt.pix.height) + ", not the " + std::to_string(options_.width) + "x" +
                          std::to_string(options_.height) + " of [camera] width/height");
    if (fmt.fmt.pix.field != V4L2_FIELD_NONE && fmt.fmt.pix.field != V4L2_FIELD_ANY)
        spdlog::warn("camera {}: interlaced frames (field {}); the vision sees both fields as one", dev,
                     fmt.fmt.pix.field);
    fourcc_ = want;
    format_name_ = fourcc_name(want);
    const int min_bpl = want == V4L2_PIX_FMT_YUYV ? 2 * options_.width : options_.width;
    bytes_per_line_ = static_cast<int>(fmt.fmt.pix.bytesperline);
    if (bytes_per_line_ == 0) bytes_per_line_ = min_bpl;
    if (bytes_per_line_ < min_bpl)
        return make_error("camera " + dev + ": bytesperline " + std::to_string(bytes_per_line_) +
                          " is less than a row");
    return {};
}

// VIDIOC_S_PARM; a refusal or another rate is a warning, not an error.
void V4l2Source::request_frame_rate() {
    const std::string& dev = options_.device;
    if (options_.fps > 0) {
        v4l2_streamparm parm{};
        parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        parm.parm.capture.timeperframe.numerator = 1;
        parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(options_.fps);
        if (xioctl(direct_, fd_, VIDIOC_S_PARM, &parm) < 0) {
            spdlog::warn("camera {}: cannot set {} fps (VIDIOC_S_PARM: {}); using the driver's rate", dev, options_.fps,
                         std::strerror(errno));
        } else {
            const auto& tpf = parm.parm.capture.timeperframe;
            if (tpf.numerator > 0 && tpf.denominator != static_cast<std::uint32_t>(options_.fps) * tpf.numerator)
                spdlog::warn("camera {}: asked for {} fps, the driver gives {}/{} fps", dev, options_.fps,
                             tpf.denominator, tpf.numerator);
        }
    }
}

// The operator's first remedy for motion blur is a shorter exposure (issue 11): set from the
// config, read back (the driver rounds to what the sensor can do) and logged. A camera without
// the control keeps its own, with a warning; the tracker then estimates the streak.
void V4l2Source::apply_controls() {
    const std::string& dev = options_.device;
    exposure_read_ms_ = -1.0;
    auto set = [&](std::uint32_t id, std::int32_t value, const char* name) {
        v4l2_control c{};
        c.id = id;
        c.value = value;
        if (xioctl(direct_, fd_, VIDIOC_S_CTRL, &c) < 0) {
            spdlog::warn("camera {}: cannot set {} to {} (VIDIOC_S_CTRL: {})", dev, name, value, std::strerror(errno));
            return false;
        }
        return true;
    };
    auto get = [&](std::uint32_t id, std::int32_t& value) {
        v4l2_control c{};
        c.id = id;
        if (xioctl(direct_, fd_, VIDIOC_G_CTRL, &c) < 0) return false;
        value = c.value;
        return true;
    };
    if (options_.exposure_ms >= 0.0) {
        // V4L2_CID_EXPOSURE_ABSOLUTE counts 100 µs.
        const auto units = static_cast<std::int32_t>(std::lround(options_.exposure_ms * 10.0));
        if (set(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "exposure_auto (manual)") &&
            set(V4L2_CID_EXPOSURE_ABSOLUTE, std::max<std::int32_t>(1, units), "exposure_absolute")) {
            std::int32_t read = 0;
            if (get(V4L2_CID_EXPOSURE_ABSOLUTE, read)) {
                exposure_read_ms_ = 0.1 * read;
                spdlog::info("camera {}: exposure {} ms (asked for {} ms)", dev, exposure_read_ms_,
                             options_.exposure_ms);
            }
        }
    }
    if (options_.gain >= 0.0 && set(V4L2_CID_GAIN, static_cast<std::int32_t>(std::lround(options_.gain)), "gain")) {
        std::int32_t read = 0;
        if (get(V4L2_CID_GAIN, read)) spdlog::info("camera {}: gain {} (asked for {})", dev, read, options_.gain);
    }
}

// The colour picture in a buffer of `length` bytes, in place (yuv.hpp's layouts): YUYV, NV12 and
// YU12 (single-planar: the chroma follows the luma at the same bytesperline, YU12's planes at half
// of it); GREY, or a buffer too short for its chroma, is grey.
YCbCrView V4l2Source::colour_view(const std::uint8_t* pixels, std::size_t length) const {
    const int w = options_.width, h = options_.height, bpl = bytes_per_line_;
    const std::size_t luma_bytes = static_cast<std::size_t>(bpl) * static_cast<std::size_t>(h);
    switch (fourcc_) {
        case V4L2_PIX_FMT_YUYV: return YCbCrView::yuyv(pixels, w, h, bpl);
        case V4L2_PIX_FMT_NV12:
            if (length >= luma_bytes + static_cast<std::size_t>(bpl) * static_cast<std::size_t>((h + 1) / 2))
                return YCbCrView::nv12(pixels, pixels + luma_bytes, w, h, bpl);
            break;
        case V4L2_PIX_FMT_YUV420: {
            const int c_bpl = bpl / 2;
            const std::size_t c_bytes = static_cast<std::size_t>(c_bpl) * static_cast<std::size_t>((h + 1) / 2);
            if (length >= luma_bytes + 2 * c_bytes)
                return YCbCrView::i420(pixels, pixels + luma_bytes, pixels + luma_bytes + c_bytes, w, h, bpl, c_bpl);
            break;
        }
        default: break;
    }
    return YCbCrView::mono(pixels, w, h, bpl);
}

// The driver's mmap buffers, each mapped (and a luma plane for YUYV) and queued.
Result<void> V4l2Source::map_buffers() {
    const std::string& dev = options_.device;
    v4l2_requestbuffers req{};
    req.count = static_cast<std::uint32_t>(options_.buffers);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (xioctl(direct_, fd_, VIDIOC_REQBUFS, &req) < 0) return device_error("VIDIOC_REQBUFS (mmap buffers)", errno);
    if (req.count < 2)
        return make_error("camera " + dev + ": the driver gives " + std::to_string(req.count) +
                          " mmap buffers, at least 2 are needed");
    buffers_.resize(req.count);
    for (std::uint32_t i = 0; i < req.count; ++i) {
        v4l2_buffer buf{};
        buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        buf.memory = V4L2_MEMORY_MMAP;
        buf.index = i;
        if (xioctl(direct_, fd_, VIDIOC_QUERYBUF, &buf) < 0) return device_error("VIDIOC_QUERYBUF", errno);
        void* p = direct_ ? ::mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, buf.m.offset)
                          : v4l2_mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, buf.m.offset);
        if (p == MAP_FAILED) return device_error("mmap of buffer " + std::to_string(i), errno);
        Buffer& b = buffers_[i];
        b.start = p;
        b.length = buf.length;
        if (fourcc_ == V4L2_PIX_FMT_YUYV) b.luma = Image(options_.width, options_.height);
    }
    for (std::uint32_t i = 0; i < req.count; ++i) {
        v4l2_buffer buf{};
        buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        buf.memory = V4L2_MEMORY_MMAP;
        buf.index = i;
        if (xioctl(direct_, fd_, VIDIOC_QBUF, &buf) < 0) return device_error("VIDIOC_QBUF", errno);
    }
    return {};
}

Result<void> V4l2Source::start_streaming() {
    const std::string& dev = options_.device;
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(direct_, fd_, VIDIOC_STREAMON, &type) < 0) return device_error("VIDIOC_STREAMON", errno);
    streaming_ = true;
    held_count_ = 0;
    have_sequence_ = false;
    pending_drops_ = 0;
    dropped_total_ = 0;
    spdlog::info("camera {} ({}): {}x{} {}{}, {} buffers", dev, card_, options_.width, options_.height, format_name_,
                 converted_ ? " (converted by libv4l2)" : "", buffers_.size());
    return {};
}

void V4l2Source::close_device() {
    if (fd_ < 0) return;
    if (streaming_) {
        v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        // After the camera vanished this fails with ENODEV: nothing left to stop.
        if (xioctl(direct_, fd_, VIDIOC_STREAMOFF, &type) < 0 && errno != ENODEV)
            spdlog::warn("camera {}: VIDIOC_STREAMOFF: {}", options_.device, std::strerror(errno));
        streaming_ = false;
    }
    for (Buffer& b : buffers_)
        if (b.start && (direct_ ? ::munmap(b.start, b.length) : v4l2_munmap(b.start, b.length)) < 0)
            spdlog::warn("camera {}: munmap: {}", options_.device, std::strerror(errno));
    if (!buffers_.empty()) {
        v4l2_requestbuffers req{};
        req.count = 0;
        req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        req.memory = V4L2_MEMORY_MMAP;
        xioctl(direct_, fd_, VIDIOC_REQBUFS, &req);  // frees the driver's buffers; fails harmlessly once vanished
    }
    buffers_.clear();
    held_count_ = 0;
    if (direct_)
        ::close(fd_);
    else
        v4l2_close(fd_);
    fd_ = -1;
}

void V4l2Source::stop() {
    if (fd_ >= 0 && held_count_ > 0)
        spdlog::warn("camera {}: stopped with {} frames still held; their pixels are gone", options_.device,
                     held_count_);
    close_device();
}

Result<GrabStatus> V4l2Source::grab(CapturedFrame& out, int timeout_ms) {
    if (fd_ < 0) return make_error("camera " + options_.device + ": grab() before start()");
    if (held_count_ >= static_cast<int>(buffers_.size())) return GrabStatus::kStarved;

    pollfd p{};
    p.fd = fd_;
    p.events = POLLIN;
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0) {
        if (errno == EINTR) return GrabStatus::kTimeout;
        return make_error("camera " + options_.device + " vanished: poll: " + std::strerror(errno));
    }
    if (r == 0) return GrabStatus::kTimeout;
    if (!(p.revents & POLLIN) && (p.revents & (POLLERR | POLLHUP | POLLNVAL)))
        return make_error("camera " + options_.device + " vanished: poll reports an error (unplugged?)");

    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (xioctl(direct_, fd_, VIDIOC_DQBUF, &buf) < 0) {
        const int err = errno;
        if (err == EAGAIN) return GrabStatus::kTimeout;
        return make_error("camera " + options_.device + " vanished: VIDIOC_DQBUF: " + std::strerror(err));
    }
    const std::int64_t dequeue_ns = monotonic_ns();
    if (buf.index >= buffers_.size())
        return make_error("camera " + options_.device + ": driver returned buffer " + std::to_string(buf.index) +
                          " of " + std::to_string(buffers_.size()));
    Buffer& b = buffers_[buf.index];

    // Sequence gaps are frames the driver dropped (nobody had a buffer queued in time).
    std::uint32_t dropped = pending_drops_;
    if (have_sequence_ && buf.sequence > last_sequence_ + 1) dropped += buf.sequence - last_sequence_ - 1;
    have_sequence_ = true;
    last_sequence_ = buf.sequence;

    const std::size_t needed =
        static_cast<std::size_t>(bytes_per_line_) * static_cast<std::size_t>(options_.height - 1) +
        static_cast<std::size_t>(fourcc_ == V4L2_PIX_FMT_YUYV ? 2 * options_.width : options_.width);
    const bool bad =
        (buf.flags & V4L2_BUF_FLAG_ERROR) != 0 || (buf.bytesused != 0 && buf.bytesused < needed) || b.length < needed;
    if (bad) {
        // A corrupt frame is a lost frame: back to the driver, counted on the next good one.
        if (!warned_short_ && !(buf.flags & V4L2_BUF_FLAG_ERROR)) {
            spdlog::warn("camera {}: frame of {} bytes, {} needed; dropped", options_.device, buf.bytesused, needed);
            warned_short_ = true;
        }
        pending_drops_ = dropped + 1;
        if (xioctl(direct_, fd_, VIDIOC_QBUF, &buf) < 0)
            return make_error("camera " + options_.device + " vanished: VIDIOC_QBUF: " + std::strerror(errno));
        return GrabStatus::kTimeout;
    }
    pending_drops_ = 0;
    dropped_total_ += dropped;

    std::int64_t capture_ns = 0;
    if ((buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
        capture_ns = static_cast<std::int64_t>(buf.timestamp.tv_sec) * 1'000'000'000 +
                     static_cast<std::int64_t>(buf.timestamp.tv_usec) * 1000;
    } else {
        if (!warned_timestamp_) {
            spdlog::warn("camera {}: the driver's timestamps are not CLOCK_MONOTONIC; using the dequeue time",
                         options_.device);
            warned_timestamp_ = true;
        }
        capture_ns = dequeue_ns;
    }

    const auto* pixels = static_cast<const std::uint8_t*>(b.start);
    if (fourcc_ == V4L2_PIX_FMT_YUYV) {
        // Y0 U Y1 V: every other byte is luma.
        for (int y = 0; y < options_.height; ++y) {
            const std::uint8_t* src = pixels + static_cast<std::ptrdiff_t>(y) * bytes_per_line_;
            std::uint8_t* dst = b.luma.data() + static_cast<std::ptrdiff_t>(y) * options_.width;
            for (int x = 0; x < options_.width; ++x) dst[x] = src[2 * x];
        }
        out.luma = b.luma.view();
    } else {
        // GREY, NV12 and YU12 start with the full-resolution luma plane.
        out.luma = ImageView{pixels, options_.width, options_.height, bytes_per_line_};
    }
    out.colour = colour_view(pixels, b.length);
    b.held = true;
    ++held_count_;
    out.sequence = buf.sequence;
    out.exposure_ms = exposure_read_ms_;
    out.buffer_index = static_cast<int>(buf.index);
    out.dropped_before = dropped;
    out.times = FrameTimestamps{};
    out.times.capture_ns = capture_ns;
    out.times.dequeue_ns = dequeue_ns;
    return GrabStatus::kFrame;
}

void V4l2Source::release(const CapturedFrame& frame) {
    if (frame.buffer_index < 0 || frame.buffer_index >= static_cast<int>(buffers_.size()) ||
        !buffers_[static_cast<std::size_t>(frame.buffer_index)].held) {
        spdlog::error("camera {}: release() of a buffer that is not held ({})", options_.device, frame.buffer_index);
        return;
    }
    buffers_[static_cast<std::size_t>(frame.buffer_index)].held = false;
    --held_count_;
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = static_cast<std::uint32_t>(frame.buffer_index);
    // A vanished camera refuses this with ENODEV; the next grab() reports it.
    if (xioctl(direct_, fd_, VIDIOC_QBUF, &buf) < 0 && errno != ENODEV)
        spdlog::warn("camera {}: cannot queue buffer {} back: {}", options_.device, frame.buffer_index,
                     std::strerror(errno));
}

std::string V4l2Source::describe() const {
    std::string s = "camera " + options_.device;
    if (!card_.empty()) s += " (" + card_ + ")";
    s += " " + std::to_string(options_.width) + "x" + std::to_string(options_.height);
    if (!format_name_.empty()) s += " " + format_name_ + (converted_ ? " via libv4l2" : "");
    if (direct_) s += " (without libv4l2)";
    if (options_.fps > 0) s += " at " + std::to_string(options_.fps) + " fps";
    return s;
}

}  // namespace teleaid
