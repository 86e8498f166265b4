#include "teleaid/capture/pgm_directory_source.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <spdlog/spdlog.h>

#include "teleaid/image/pgm.hpp"

namespace teleaid {
namespace {

bool has_pgm_extension(const std::filesystem::path& p) {
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext == ".pgm";
}

}  // namespace

PgmDirectorySource::PgmDirectorySource(FileSourceOptions options) : options_(std::move(options)) {}

Result<void> PgmDirectorySource::start() {
    stop();
    if (pool_.held_count() > 0) return frames_still_held(options_.path, pool_);
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::directory_iterator it(options_.path, ec);
    if (ec) return make_error(options_.path + ": cannot list the PGM directory: " + ec.message());
    files_.clear();
    for (const fs::directory_entry& e : it) {
        std::error_code fec;
        if (e.is_regular_file(fec) && has_pgm_extension(e.path())) files_.push_back(e.path().string());
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) return make_error(options_.path + ": no .pgm files in the directory");

    // The first readable file sets the size; unreadable ones before it are reported once here.
    skipped_ = 0;
    std::size_t first = 0;
    for (; first < files_.size(); ++first) {
        const Result<Image> image = read_pgm(files_[first]);
        if (image) {
            width_ = image->width();
            height_ = image->height();
            break;
        }
        spdlog::warn("{}: skipped: {}", files_[first], image.message());
        ++skipped_;
    }
    if (first == files_.size())
        return make_error(options_.path + ": none of its " + std::to_string(files_.size()) + " .pgm files is readable");
    if ((options_.expected_width > 0 && width_ != options_.expected_width) ||
        (options_.expected_height > 0 && height_ != options_.expected_height))
        return make_error(files_[first] + ": image is " + std::to_string(width_) + "x" + std::to_string(height_) +
                          ", the camera in the config is " + std::to_string(options_.expected_width) + "x" +
                          std::to_string(options_.expected_height));
    pool_.configure(options_.buffers, width_, height_);
    pacer_.start(period_ns_of(options_.fps));
    next_file_ = first;
    pending_skips_ = static_cast<std::uint32_t>(skipped_);
    started_ = true;
    return {};
}

void PgmDirectorySource::stop() {
    started_ = false;
    if (!pool_.clear())
        spdlog::error("{}: stopped with {} frames still held (kept until they are released)", options_.path,
                      pool_.held_count());
}

Result<GrabStatus> PgmDirectorySource::grab(CapturedFrame& out, int timeout_ms) {
    if (!started_) return make_error(options_.path + ": grab() before start()");
    if (next_file_ >= files_.size()) return GrabStatus::kEnd;
    const int slot = pool_.acquire();
    if (slot < 0) return GrabStatus::kStarved;
    const bool paced = options_.paced && options_.fps > 0.0;
    std::int64_t due_ns = 0;
    if (paced && !pacer_.wait(timeout_ms, due_ns)) {
        pool_.unacquire(slot);
        return GrabStatus::kTimeout;
    }
    // The next readable file of the right size; the others are reported and skipped (those
    // skipped at start() count towards the first frame's dropped_before).
    for (; next_file_ < files_.size(); ++next_file_) {
        const std::string& file = files_[next_file_];
        Result<Image> image = read_pgm(file);
        if (!image) {
            spdlog::warn("{}: skipped: {}", file, image.message());
            ++skipped_;
            ++pending_skips_;
            continue;
        }
        if (image->width() != width_ || image->height() != height_) {
            spdlog::warn("{}: skipped: image is {}x{}, the sequence is {}x{}", file, image->width(), image->height(),
                         width_, height_);
            ++skipped_;
            ++pending_skips_;
            continue;
        }
        Image& dst = pool_.image(slot);
        std::memcpy(dst.data(), image->data(), static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
        const std::int64_t now = monotonic_ns();
        if (paced) pacer_.advance();
        out.luma = dst.view();
        out.sequence = next_file_;
        out.buffer_index = slot;
        out.dropped_before = pending_skips_;
        pending_skips_ = 0;
        out.times = FrameTimestamps{};
        out.times.capture_ns = paced ? due_ns : now;
        out.times.dequeue_ns = now;
        ++next_file_;
        return GrabStatus::kFrame;
    }
    pool_.unacquire(slot);
    return GrabStatus::kEnd;
}

void PgmDirectorySource::release(const CapturedFrame& frame) {
    if (!pool_.release(frame.buffer_index))
        spdlog::error("{}: release() of a frame that is not held (buffer {})", options_.path, frame.buffer_index);
}

const std::string& PgmDirectorySource::file_of(std::uint64_t sequence) const {
    static const std::string kNone;
    return sequence < files_.size() ? files_[sequence] : kNone;
}

std::string PgmDirectorySource::describe() const {
    return "pgm directory " + options_.path + " (" + std::to_string(files_.size()) + " files)";
}

}  // namespace teleaid
