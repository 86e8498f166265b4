// A YUV4MPEG2 file as a frame source (luma, and 4:2:0 colour where asked): every frame in order, then kEnd. Never live:
// it waits for the pipeline, so a replay sees every frame. Frames are read into a pool of
// preallocated images; grab() allocates nothing once started. The header is parsed and
// checked by image/y4m.hpp; frames are read here (Y4mReader::read_frame builds its error
// context string on every frame, which would allocate in the loop).
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/source.hpp"

namespace teleaid {

struct FileSourceOptions {
    std::string path;
    int buffers = 4;         // frames in the pool (at most this many held at once)
    bool paced = true;       // at the file's frame rate (or fps), else as fast as taken
    double fps = 60.0;       // pacing rate when the file does not say (Y4M) or always (PGM)
    int expected_width = 0;  // start() refuses a file of another size (0: any)
    int expected_height = 0;
    // Y4M: keep a 4:2:0 file's chroma in each frame's `colour` (the scene camera); a mono file's
    // frames are grey, and other chroma layouts are refused by start().
    bool colour = false;
};

// Threading: every method from one thread (the capture thread). The pixels of a held frame
// may be read from any thread until it is released.
class Y4mSource final : public Source {
public:
    explicit Y4mSource(FileSourceOptions options);
    ~Y4mSource() override;

    // Opens the file and reads its header; rewinds if already started.
    Result<void> start() override;
    void stop() override;
    // kFrame, kTimeout (paced: not yet time), kStarved, kEnd; a truncated or malformed frame is
    // an Error naming the file and frame.
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override;
    void release(const CapturedFrame& frame) override;

    int buffer_count() const override { return options_.buffers; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool live() const override { return false; }
    std::string describe() const override;
    // The rate frames are paced at (the file's, or options.fps when it has none).
    double fps() const { return fps_; }

private:
    FileSourceOptions options_;
    Result<bool> read_frame(Image& luma, std::uint8_t* chroma);

    std::FILE* file_ = nullptr;
    std::size_t chroma_bytes_ = 0;
    bool keep_chroma_ = false;  // options_.colour and a 4:2:0 file
    std::vector<std::uint8_t> chroma_scratch_;
    FramePool pool_;
    ReplayPacer pacer_;
    int width_ = 0;
    int height_ = 0;
    double fps_ = 0.0;
    std::uint64_t next_sequence_ = 0;
    bool ended_ = false;
};

}  // namespace teleaid
