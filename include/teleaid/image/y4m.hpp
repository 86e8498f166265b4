// YUV4MPEG2 sequences (what ffmpeg and mpv read and write). Colour spaces `mono`, 420 (all
// 4:2:0 variants: 420jpeg, 420paldv, 420mpeg2, 420), 422 and 444 are accepted; only the luma
// plane is used. Only 8-bit formats are accepted.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "teleaid/image/image.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

struct Y4mHeader {
    int width = 0;
    int height = 0;
    int fps_num = 0;  // 0 when the file does not say
    int fps_den = 1;
    std::string colorspace = "420jpeg";
    // Bytes of chroma that follow the luma plane in each frame.
    std::size_t chroma_bytes = 0;
};

// Parses the stream header line (without its trailing newline). `name` is used in errors.
Result<Y4mHeader> parse_y4m_header(const std::string& line, const std::string& name);

// Reads frames one at a time; owns its FILE. Not thread-safe; one reader per thread.
class Y4mReader {
public:
    static Result<std::unique_ptr<Y4mReader>> open(const std::string& path);
    ~Y4mReader();
    Y4mReader(const Y4mReader&) = delete;
    Y4mReader& operator=(const Y4mReader&) = delete;

    const Y4mHeader& header() const { return header_; }
    // Reads the next frame's luma into `luma` (must be width × height, tightly packed).
    // Returns true on a frame, false at a clean end of file, or an error for a truncated or
    // malformed frame (naming the file and frame index).
    Result<bool> read_frame(MutableImageView luma);
    // The same, and for a 4:2:0 stream its Cb and Cr planes into `chroma` (chroma_bytes() of
    // them: Cb then Cr, each ceil(w/2) × ceil(h/2)); a mono stream's are set to 128. An error for
    // 4:2:2 and 4:4:4 streams.
    Result<bool> read_frame(MutableImageView luma, std::uint8_t* chroma);
    bool is_420_or_mono() const;
    std::size_t chroma_420_bytes() const {
        return 2 * static_cast<std::size_t>((header_.width + 1) / 2) *
               static_cast<std::size_t>((header_.height + 1) / 2);
    }
    int frames_read() const { return frames_read_; }
    // Seeks back to the first frame.
    Result<void> rewind();

private:
    Y4mReader(std::FILE* f, std::string path, Y4mHeader header, long data_start);
    std::FILE* file_;
    std::string path_;
    Y4mHeader header_;
    long data_start_;
    int frames_read_ = 0;
    std::vector<std::uint8_t> chroma_scratch_;
};

// The one Y4M writer: a mono (`C mono`) or 4:2:0 (`C420jpeg`, full range) sequence. Not
// atomic (sequences are long); flushed on close.
class Y4mWriter {
public:
    enum class Chroma { kMono, k420jpeg };
    static Result<std::unique_ptr<Y4mWriter>> create(const std::string& path, int width, int height, int fps_num,
                                                     int fps_den, Chroma chroma = Chroma::kMono);
    ~Y4mWriter();
    Y4mWriter(const Y4mWriter&) = delete;
    Y4mWriter& operator=(const Y4mWriter&) = delete;
    // A mono stream's frame: the luma view must have the stream's size.
    Result<void> write_frame(ImageView luma);
    // A whole frame's planes as stored (Y, then Cb and Cr for 4:2:0): frame_bytes() of them.
    Result<void> write_frame_planes(const std::uint8_t* planes, std::size_t bytes);
    std::size_t frame_bytes() const;
    Result<void> close();

private:
    Y4mWriter(std::FILE* f, std::string path, int width, int height, Chroma chroma);
    std::FILE* file_;
    std::string path_;
    int width_;
    int height_;
    Chroma chroma_;
    int frames_ = 0;
};

}  // namespace teleaid
