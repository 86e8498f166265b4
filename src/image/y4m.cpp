#include "teleaid/image/y4m.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string_view>

#include "teleaid/image/input_file.hpp"
#include "teleaid/image/pgm.hpp"  // kMaxImagePixels

namespace teleaid {
namespace {

// Longest stream or frame header line accepted; real ones are well under 100 bytes, and a
// binary file mistaken for Y4M must not be read to its end looking for a newline.
constexpr std::size_t kMaxLineBytes = 1024;
// Chroma is skipped through a buffer of at most this size, allocated once per reader.
constexpr std::size_t kScratchBytes = 64 * 1024;
constexpr std::string_view kMagic = "YUV4MPEG2";

// Strict positive decimal (no sign, no trailing junk), capped so it cannot overflow.
bool parse_positive(std::string_view s, long long& out) {
    if (s.empty() || s.size() > 12) return false;
    long long v = 0;
    for (const char c : s) {
        if (c < '0' || c > '9') return false;
        v = v * 10 + (c - '0');
    }
    if (v <= 0) return false;
    out = v;
    return true;
}

bool parse_ratio(std::string_view s, long long& num, long long& den) {
    const auto colon = s.find(':');
    if (colon == std::string_view::npos) return false;
    return parse_positive(s.substr(0, colon), num) && parse_positive(s.substr(colon + 1), den);
}

// Chroma bytes per frame for an 8-bit colour space; false if unsupported.
bool chroma_bytes_for(std::string_view cs, std::size_t w, std::size_t h, std::size_t& out) {
    const std::size_t hw = (w + 1) / 2, hh = (h + 1) / 2;
    if (cs == "mono") {
        out = 0;
    } else if (cs == "420jpeg" || cs == "420paldv" || cs == "420mpeg2" || cs == "420") {
        out = 2 * hw * hh;
    } else if (cs == "422") {
        out = 2 * hw * h;
    } else if (cs == "444") {
        out = 2 * w * h;
    } else if (cs == "444alpha") {
        out = 3 * w * h;  // two chroma planes and an alpha plane
    } else if (cs == "411") {
        out = 2 * ((w + 3) / 4) * h;
    } else {
        return false;
    }
    return true;
}

// ffmpeg's names for deeper formats: 420p10, 422p12, 444p16, mono16, …
bool is_high_bit_depth(std::string_view cs) {
    if (cs.size() > 4 && cs.substr(0, 4) == "mono") return true;
    const auto p = cs.find('p');
    return p != std::string_view::npos && p + 1 < cs.size() && cs[p + 1] >= '0' && cs[p + 1] <= '9';
}

enum class LineRead { ok, eof_at_start, eof_inside, too_long };

// Reads up to '\n' (not stored). Distinguishes a clean end of file (nothing read) from a
// line cut short.
LineRead read_line(std::FILE* f, std::string& line) {
    line.clear();
    for (;;) {
        const int c = std::getc(f);
        if (c == EOF) return line.empty() ? LineRead::eof_at_start : LineRead::eof_inside;
        if (c == '\n') return LineRead::ok;
        if (line.size() >= kMaxLineBytes) return LineRead::too_long;
        line.push_back(static_cast<char>(c));
    }
}

std::string errno_text() { return std::strerror(errno); }

}  // namespace

Result<Y4mHeader> parse_y4m_header(const std::string& line, const std::string& name) {
    const std::string_view s(line);
    if (s.size() < kMagic.size() || s.substr(0, kMagic.size()) != kMagic ||
        (s.size() > kMagic.size() && s[kMagic.size()] != ' '))
        return make_error(name + ": not a YUV4MPEG2 file (bad magic)");
    if (s.size() > kMaxLineBytes) return make_error(name + ": Y4M header line too long");

    Y4mHeader h;
    long long w = 0, hgt = 0;
    std::string colorspace = "420jpeg";  // the format's default when C is absent
    std::size_t pos = kMagic.size();
    while (pos < s.size()) {
        if (s[pos] == ' ') {
            ++pos;
            continue;
        }
        const auto end = std::min(s.find(' ', pos), s.size());
        const std::string_view tok = s.substr(pos, end - pos);
        pos = end;
        const std::string_view val = tok.substr(1);
        switch (tok[0]) {
            case 'W':
                if (!parse_positive(val, w)) return make_error(name + ": bad Y4M width '" + std::string(tok) + "'");
                break;
            case 'H':
                if (!parse_positive(val, hgt)) return make_error(name + ": bad Y4M height '" + std::string(tok) + "'");
                break;
            case 'F': {
                long long num = 0, den = 0;
                if (!parse_ratio(val, num, den) || num > 1000000000 || den > 1000000000)
                    return make_error(name + ": bad Y4M frame rate '" + std::string(tok) + "'");
                h.fps_num = static_cast<int>(num);
                h.fps_den = static_cast<int>(den);
                break;
            }
            case 'C': colorspace = std::string(val); break;
            default:
                // I (interlacing), A (aspect), X (extensions) and anything unknown: not needed
                // to find the luma plane.
                break;
        }
    }
    if (w == 0 || hgt == 0) return make_error(name + ": Y4M header lacks W or H");
    // Each side first: two 12-digit sides would overflow the product.
    if (w > kMaxImagePixels || hgt > kMaxImagePixels || w * hgt > kMaxImagePixels)
        return make_error(name + ": Y4M frame too large: " + std::to_string(w) + "x" + std::to_string(hgt) +
                          " exceeds " + std::to_string(kMaxImagePixels) + " pixels");
    h.width = static_cast<int>(w);
    h.height = static_cast<int>(hgt);
    if (!chroma_bytes_for(colorspace, static_cast<std::size_t>(w), static_cast<std::size_t>(hgt), h.chroma_bytes)) {
        if (is_high_bit_depth(colorspace))
            return make_error(name + ": Y4M colour space '" + colorspace + "' not supported (8-bit only)");
        return make_error(name + ": unsupported Y4M colour space '" + colorspace + "'");
    }
    h.colorspace = colorspace;
    return h;
}

// ---- Y4mReader ----

Y4mReader::Y4mReader(std::FILE* f, std::string path, Y4mHeader header, long data_start)
    : file_(f), path_(std::move(path)), header_(std::move(header)), data_start_(data_start) {
    chroma_scratch_.resize(std::min(header_.chroma_bytes, kScratchBytes));
}

Y4mReader::~Y4mReader() {
    if (file_) std::fclose(file_);
}

Result<std::unique_ptr<Y4mReader>> Y4mReader::open(const std::string& path) {
    Result<std::FILE*> opened = fopen_input_file(path, "Y4M recording");
    if (!opened) return opened.error();
    std::FILE* f = *opened;
    std::string line;
    const LineRead r = read_line(f, line);
    if (r != LineRead::ok) {
        std::fclose(f);
        if (r == LineRead::eof_at_start) return make_error(path + ": empty file, not a YUV4MPEG2 stream");
        if (r == LineRead::too_long) return make_error(path + ": Y4M header line too long (or not a Y4M file)");
        return make_error(path + ": truncated Y4M header");
    }
    auto header = parse_y4m_header(line, path);
    if (!header) {
        std::fclose(f);
        return header.error();
    }
    const long data_start = std::ftell(f);  // -1 on a pipe: rewind() then reports it
    return std::unique_ptr<Y4mReader>(new Y4mReader(f, path, std::move(header.value()), data_start));
}

Result<bool> Y4mReader::read_frame(MutableImageView luma, std::uint8_t* chroma) {
    const std::string where = path_ + ": frame " + std::to_string(frames_read_);
    if (chroma && !is_420_or_mono())
        return make_error(path_ + ": colour space '" + header_.colorspace +
                          "': only 4:2:0 and mono are shown in colour");
    if (luma.data == nullptr || luma.width != header_.width || luma.height != header_.height ||
        luma.stride < luma.width)
        return make_error(where + ": luma buffer " + std::to_string(luma.width) + "x" + std::to_string(luma.height) +
                          " does not match the stream's " + std::to_string(header_.width) + "x" +
                          std::to_string(header_.height));

    std::string line;
    switch (read_line(file_, line)) {
        case LineRead::eof_at_start:
            if (std::ferror(file_)) return make_error(where + ": read error");
            return false;
        case LineRead::eof_inside: return make_error(where + ": truncated FRAME header");
        case LineRead::too_long: return make_error(where + ": bad FRAME marker (line too long)");
        case LineRead::ok: break;
    }
    if (line.compare(0, 5, "FRAME") != 0 || (line.size() > 5 && line[5] != ' '))
        return make_error(where + ": bad FRAME marker");

    const auto w = static_cast<std::size_t>(header_.width);
    const std::size_t expected = w * static_cast<std::size_t>(header_.height) + header_.chroma_bytes;
    std::size_t got = 0;
    if (static_cast<std::size_t>(luma.stride) == w) {
        got = std::fread(luma.data, 1, w * static_cast<std::size_t>(header_.height), file_);
    } else {
        for (int y = 0; y < header_.height; ++y) {
            const std::size_t n = std::fread(luma.row(y), 1, w, file_);
            got += n;
            if (n < w) break;
        }
    }
    // Chroma is read rather than seeked over, so a frame cut short inside chroma is caught
    // and pipes work.
    if (chroma && got == w * static_cast<std::size_t>(header_.height)) {
        if (header_.chroma_bytes == 0)
            std::memset(chroma, 128, chroma_420_bytes());
        else
            got += std::fread(chroma, 1, header_.chroma_bytes, file_);
    } else if (got == w * static_cast<std::size_t>(header_.height)) {
        std::size_t left = header_.chroma_bytes;
        while (left > 0) {
            const std::size_t want = std::min(left, chroma_scratch_.size());
            const std::size_t n = std::fread(chroma_scratch_.data(), 1, want, file_);
            got += n;
            left -= n;
            if (n < want) break;
        }
    }
    if (got < expected) {
        if (std::ferror(file_)) return make_error(where + ": read error");
        return make_error(where + ": truncated: expected " + std::to_string(expected) + " bytes, got " +
                          std::to_string(got));
    }
    ++frames_read_;
    return true;
}

bool Y4mReader::is_420_or_mono() const {
    const std::string& cs = header_.colorspace;
    return cs == "mono" || cs == "420jpeg" || cs == "420paldv" || cs == "420mpeg2" || cs == "420";
}

Result<bool> Y4mReader::read_frame(MutableImageView luma) { return read_frame(luma, nullptr); }

Result<void> Y4mReader::rewind() {
    if (data_start_ < 0 || std::fseek(file_, data_start_, SEEK_SET) != 0)
        return make_error(path_ + ": cannot rewind: " + errno_text());
    std::clearerr(file_);
    frames_read_ = 0;
    return {};
}

// ---- Y4mWriter ----

Y4mWriter::Y4mWriter(std::FILE* f, std::string path, int width, int height, Chroma chroma)
    : file_(f), path_(std::move(path)), width_(width), height_(height), chroma_(chroma) {}

Y4mWriter::~Y4mWriter() {
    if (file_) std::fclose(file_);
}

Result<std::unique_ptr<Y4mWriter>> Y4mWriter::create(const std::string& path, int width, int height, int fps_num,
                                                     int fps_den, Chroma chroma) {
    if (width <= 0 || height <= 0 || static_cast<long long>(width) * static_cast<long long>(height) > kMaxImagePixels)
        return make_error(path + ": bad Y4M frame size " + std::to_string(width) + "x" + std::to_string(height));
    // A reader's "unknown" rate (0) is written as 30:1: players need some F token.
    if (fps_num == 0) {
        fps_num = 30;
        fps_den = 1;
    }
    if (fps_num < 0 || fps_den <= 0)
        return make_error(path + ": bad Y4M frame rate " + std::to_string(fps_num) + ":" + std::to_string(fps_den));
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return make_error(path + ": cannot create: " + errno_text());
    const char* colour = chroma == Chroma::kMono ? "mono" : "420jpeg";
    if (std::fprintf(f, "YUV4MPEG2 W%d H%d F%d:%d Ip A1:1 C%s\n", width, height, fps_num, fps_den, colour) < 0) {
        const std::string err = errno_text();
        std::fclose(f);
        return make_error(path + ": write failed: " + err);
    }
    return std::unique_ptr<Y4mWriter>(new Y4mWriter(f, path, width, height, chroma));
}

std::size_t Y4mWriter::frame_bytes() const {
    const std::size_t luma = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
    if (chroma_ == Chroma::kMono) return luma;
    const std::size_t cw = static_cast<std::size_t>(width_ + 1) / 2, ch = static_cast<std::size_t>(height_ + 1) / 2;
    return luma + 2 * cw * ch;
}

Result<void> Y4mWriter::write_frame_planes(const std::uint8_t* planes, std::size_t bytes) {
    if (!file_) return make_error(path_ + ": write after close");
    if (planes == nullptr || bytes != frame_bytes())
        return make_error(path_ + ": frame of " + std::to_string(bytes) + " bytes, the stream's are " +
                          std::to_string(frame_bytes()));
    if (std::fputs("FRAME\n", file_) < 0 || std::fwrite(planes, 1, bytes, file_) != bytes)
        return make_error(path_ + ": write frame " + std::to_string(frames_) + ": " + errno_text());
    ++frames_;
    return {};
}

Result<void> Y4mWriter::write_frame(ImageView luma) {
    if (!file_) return make_error(path_ + ": write after close");
    if (chroma_ != Chroma::kMono) return make_error(path_ + ": a 4:2:0 stream takes whole frames (write_frame_planes)");
    if (luma.data == nullptr || luma.width != width_ || luma.height != height_)
        return make_error(path_ + ": frame " + std::to_string(luma.width) + "x" + std::to_string(luma.height) +
                          " does not match the stream's " + std::to_string(width_) + "x" + std::to_string(height_));
    bool ok = std::fputs("FRAME\n", file_) >= 0;
    const auto w = static_cast<std::size_t>(width_);
    for (int y = 0; ok && y < height_; ++y) ok = std::fwrite(luma.row(y), 1, w, file_) == w;
    if (!ok) return make_error(path_ + ": write failed: " + errno_text());
    ++frames_;
    return {};
}

Result<void> Y4mWriter::close() {
    if (!file_) return {};
    const bool flushed = std::fflush(file_) == 0;
    const std::string err = flushed ? std::string() : errno_text();
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    if (!flushed || !closed)
        return make_error(path_ + ": write failed on close: " + (err.empty() ? errno_text() : err));
    return {};
}

}  // namespace teleaid
