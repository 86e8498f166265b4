#include "teleaid/capture/y4m_source.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

#include "teleaid/image/y4m.hpp"

namespace teleaid {
namespace {

constexpr std::size_t kChromaChunk = 64 * 1024;  // chroma is read through this much scratch
constexpr int kMaxFrameLine = 1024;              // "FRAME" plus optional parameters

}  // namespace

Y4mSource::Y4mSource(FileSourceOptions options) : options_(std::move(options)) {}

Y4mSource::~Y4mSource() { stop(); }

Result<void> Y4mSource::start() {
    stop();
    if (pool_.held_count() > 0) return frames_still_held(options_.path, pool_);
    Y4mHeader h;
    {
        // The header: parsed and checked by the reader.
        auto reader = Y4mReader::open(options_.path);
        if (!reader) return reader.error();
        h = reader.value()->header();
    }
    if ((options_.expected_width > 0 && h.width != options_.expected_width) ||
        (options_.expected_height > 0 && h.height != options_.expected_height))
        return make_error(options_.path + ": frames are " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                          ", the camera in the config is " + std::to_string(options_.expected_width) + "x" +
                          std::to_string(options_.expected_height));
    const std::size_t chroma_420 = 2 * Yuv420Image::chroma_size(h.width, h.height);
    if (options_.colour && h.chroma_bytes != 0 && h.chroma_bytes != chroma_420)
        return make_error(options_.path + ": colour space '" + h.colorspace +
                          "': the scene camera's recording must be 4:2:0 or mono");
    std::FILE* f = std::fopen(options_.path.c_str(), "rb");
    if (!f) return make_error(options_.path + ": cannot open: " + std::strerror(errno));
    int c;
    while ((c = std::getc(f)) != EOF && c != '\n') {}
    if (c != '\n') {
        std::fclose(f);
        return make_error(options_.path + ": truncated Y4M header");
    }
    file_ = f;
    width_ = h.width;
    height_ = h.height;
    chroma_bytes_ = h.chroma_bytes;
    chroma_scratch_.resize(std::min(chroma_bytes_, kChromaChunk));
    fps_ = h.fps_num > 0 && h.fps_den > 0 ? static_cast<double>(h.fps_num) / h.fps_den : options_.fps;
    keep_chroma_ = options_.colour && chroma_bytes_ == chroma_420;
    pool_.configure(options_.buffers, width_, height_, keep_chroma_ ? chroma_bytes_ : 0);
    pacer_.start(period_ns_of(fps_));
    next_sequence_ = 0;
    ended_ = false;
    return {};
}

void Y4mSource::stop() {
    if (!file_) return;
    std::fclose(file_);
    file_ = nullptr;
    if (!pool_.clear())
        spdlog::error("{}: stopped with {} frames still held (kept until they are released)", options_.path,
                      pool_.held_count());
}

Result<bool> Y4mSource::read_frame(Image& luma, std::uint8_t* chroma) {
    auto fail = [&](const char* what) {
        return make_error(options_.path + ": frame " + std::to_string(next_sequence_) + ": " + what);
    };
    // "FRAME[ params]\n"
    char line[6] = {};
    int n = 0, c;
    while ((c = std::getc(file_)) != EOF && c != '\n') {
        if (n < 5) line[n] = static_cast<char>(c);
        if (++n > kMaxFrameLine) return fail("bad FRAME marker (line too long)");
    }
    if (c == EOF && n == 0) {
        if (std::ferror(file_)) return fail("read error");
        return false;
    }
    if (c == EOF) return fail("truncated FRAME header");
    if (n < 5 || std::memcmp(line, "FRAME", 5) != 0) return fail("bad FRAME marker");
    const std::size_t luma_bytes = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
    if (std::fread(luma.data(), 1, luma_bytes, file_) != luma_bytes)
        return fail(std::ferror(file_) ? "read error" : "truncated luma");
    if (chroma) {
        if (std::fread(chroma, 1, chroma_bytes_, file_) != chroma_bytes_)
            return fail(std::ferror(file_) ? "read error" : "truncated chroma");
        return true;
    }
    // Chroma is read rather than seeked over, so a cut inside it is caught and pipes work.
    for (std::size_t left = chroma_bytes_; left > 0;) {
        const std::size_t want = std::min(left, chroma_scratch_.size());
        if (std::fread(chroma_scratch_.data(), 1, want, file_) != want)
            return fail(std::ferror(file_) ? "read error" : "truncated chroma");
        left -= want;
    }
    return true;
}

Result<GrabStatus> Y4mSource::grab(CapturedFrame& out, int timeout_ms) {
    if (!file_) return make_error(options_.path + ": grab() before start()");
    if (ended_) return GrabStatus::kEnd;
    const int slot = pool_.acquire();
    if (slot < 0) return GrabStatus::kStarved;
    const bool paced = options_.paced && fps_ > 0.0;
    std::int64_t due_ns = 0;
    if (paced && !pacer_.wait(timeout_ms, due_ns)) {
        pool_.unacquire(slot);
        return GrabStatus::kTimeout;
    }
    Image& image = pool_.image(slot);
    const Result<bool> got = read_frame(image, keep_chroma_ ? pool_.chroma(slot) : nullptr);
    if (!got || !got.value()) {
        pool_.unacquire(slot);
        ended_ = true;  // after a damaged frame nothing more is read either
        if (!got) return got.error();
        return GrabStatus::kEnd;
    }
    const std::int64_t now = monotonic_ns();
    if (paced) pacer_.advance();
    out.luma = image.view();
    if (keep_chroma_) {
        const std::uint8_t* cb = pool_.chroma(slot);
        out.colour =
            YCbCrView::i420(image.data(), cb, cb + chroma_bytes_ / 2, width_, height_, width_, (width_ + 1) / 2);
    } else {
        out.colour = options_.colour ? YCbCrView::mono(image.data(), width_, height_, width_) : YCbCrView{};
    }
    out.sequence = next_sequence_++;
    out.buffer_index = slot;
    out.dropped_before = 0;
    out.times = FrameTimestamps{};
    out.times.capture_ns = paced ? due_ns : now;
    out.times.dequeue_ns = now;
    return GrabStatus::kFrame;
}

void Y4mSource::release(const CapturedFrame& frame) {
    if (!pool_.release(frame.buffer_index))
        spdlog::error("{}: release() of a frame that is not held (buffer {})", options_.path, frame.buffer_index);
}

std::string Y4mSource::describe() const {
    std::string s = "y4m " + options_.path;
    if (width_ > 0) s += " " + std::to_string(width_) + "x" + std::to_string(height_);
    if (options_.paced && fps_ > 0.0) {
        char rate[32];
        std::snprintf(rate, sizeof rate, " paced at %.3g fps", fps_);
        s += rate;
    } else {
        s += " unpaced";
    }
    return s;
}

}  // namespace teleaid
