// A directory of PGM (P5) files as a frame source, in name order, then kEnd. Never live (it
// waits for the pipeline). A file that cannot be read is reported (a warning naming it) and
// skipped; so is one of another size than the first. The frame's sequence is the file's
// position in the sorted list, and dropped_before counts the files skipped just before it.
#pragma once

#include <string>
#include <vector>

#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/source.hpp"
#include "teleaid/capture/y4m_source.hpp"  // FileSourceOptions

namespace teleaid {

// Threading: every method from one thread (the capture thread). The pixels of a held frame
// may be read from any thread until it is released.
class PgmDirectorySource final : public Source {
public:
    // options.path is the directory; options.fps paces it when options.paced.
    explicit PgmDirectorySource(FileSourceOptions options);

    // Lists *.pgm files (any case) and reads the first readable one for the size. Errors: the
    // directory cannot be listed, holds no PGM files, or none of them is readable.
    Result<void> start() override;
    void stop() override;
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override;
    void release(const CapturedFrame& frame) override;

    int buffer_count() const override { return options_.buffers; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool live() const override { return false; }
    std::string describe() const override;

    // The file a frame came from (its sequence), "" if out of range.
    const std::string& file_of(std::uint64_t sequence) const;
    int files_skipped() const { return skipped_; }

private:
    FileSourceOptions options_;
    std::vector<std::string> files_;
    FramePool pool_;
    ReplayPacer pacer_;
    std::size_t next_file_ = 0;
    int width_ = 0;
    int height_ = 0;
    int skipped_ = 0;
    std::uint32_t pending_skips_ = 0;  // files skipped since the last frame
    bool started_ = false;
};

}  // namespace teleaid
