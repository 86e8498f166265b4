#include "teleaid/image/pgm.hpp"

#include "teleaid/image/input_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string_view>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid {
namespace {

// Netpbm whitespace: blanks, TABs, CRs, LFs, VTs and FFs.
bool is_pnm_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Header fields are separated by whitespace and '#' comments (to end of line).
void skip_space_and_comments(std::string_view bytes, std::size_t& pos) {
    while (pos < bytes.size()) {
        if (is_pnm_space(bytes[pos])) {
            ++pos;
        } else if (bytes[pos] == '#') {
            while (pos < bytes.size() && bytes[pos] != '\n' && bytes[pos] != '\r') ++pos;
        } else {
            return;
        }
    }
}

// A decimal header field. Capped well above any accepted value so it cannot overflow.
bool read_header_number(std::string_view bytes, std::size_t& pos, long long& out) {
    skip_space_and_comments(bytes, pos);
    if (pos >= bytes.size() || bytes[pos] < '0' || bytes[pos] > '9') return false;
    long long v = 0;
    while (pos < bytes.size() && bytes[pos] >= '0' && bytes[pos] <= '9') {
        v = v * 10 + (bytes[pos] - '0');
        if (v > (1LL << 40)) return false;
        ++pos;
    }
    out = v;
    return true;
}

}  // namespace

Result<Image> parse_pgm(const std::string& bytes, const std::string& name) {
    const std::string_view b(bytes);
    if (b.empty()) return make_error(name + ": empty file, not a PGM");
    if (b.size() < 2 || b[0] != 'P' || b[1] != '5') {
        if (b.size() >= 2 && b[0] == 'P' && b[1] == '2')
            return make_error(name + ": ASCII PGM (P2) not supported, only binary P5");
        return make_error(name + ": not a binary PGM (expected magic 'P5')");
    }
    std::size_t pos = 2;
    if (pos >= b.size() || !(is_pnm_space(b[pos]) || b[pos] == '#'))
        return make_error(name + ": malformed PGM header after magic");

    long long width = 0, height = 0, maxval = 0;
    if (!read_header_number(b, pos, width)) return make_error(name + ": malformed PGM header: bad width");
    if (!read_header_number(b, pos, height)) return make_error(name + ": malformed PGM header: bad height");
    if (!read_header_number(b, pos, maxval)) return make_error(name + ": malformed PGM header: bad maxval");
    // Exactly one whitespace character separates maxval from the raster.
    if (pos >= b.size() || !is_pnm_space(b[pos]))
        return make_error(name + ": malformed PGM header: no whitespace after maxval");
    ++pos;

    if (width <= 0 || height <= 0)
        return make_error(name + ": bad PGM size " + std::to_string(width) + "x" + std::to_string(height));
    // Each side up to 2^40: the product is compared by division so it cannot overflow.
    if (width > kMaxImagePixels || height > kMaxImagePixels / width)
        return make_error(name + ": PGM too large: " + std::to_string(width) + "x" + std::to_string(height) +
                          " exceeds " + std::to_string(kMaxImagePixels) + " pixels");
    if (maxval > 255) return make_error(name + ": 16-bit PGM not supported (maxval " + std::to_string(maxval) + ")");
    if (maxval < 1) return make_error(name + ": bad PGM maxval " + std::to_string(maxval));

    const auto expected = static_cast<std::size_t>(width * height);
    const std::size_t available = b.size() - pos;
    if (available < expected)
        return make_error(name + ": truncated: expected " + std::to_string(expected) + " bytes of pixels, got " +
                          std::to_string(available));

    Image image(static_cast<int>(width), static_cast<int>(height));
    std::memcpy(image.data(), b.data() + pos, expected);
    return image;
}

Result<Image> read_pgm(const std::string& path) {
    Result<std::FILE*> opened = fopen_input_file(path, "PGM image");
    if (!opened) return opened.error();
    std::FILE* f = *opened;
    // Read no more than the largest acceptable file: trailing bytes are ignored anyway, and a
    // huge file must not become a huge allocation.
    constexpr std::size_t kMaxHeader = 64 * 1024;
    constexpr std::size_t kMaxBytes = static_cast<std::size_t>(kMaxImagePixels) + kMaxHeader;
    std::string bytes;
    char chunk[64 * 1024];
    while (bytes.size() < kMaxBytes) {
        const std::size_t want = std::min(sizeof chunk, kMaxBytes - bytes.size());
        const std::size_t got = std::fread(chunk, 1, want, f);
        bytes.append(chunk, got);
        if (got < want) break;
    }
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) return make_error(path + ": read error");
    return parse_pgm(bytes, path);
}

Result<void> write_pgm(const std::string& path, ImageView image) {
    if (image.empty()) return make_error(path + ": cannot write an empty image");
    std::string bytes = "P5\n" + std::to_string(image.width) + " " + std::to_string(image.height) + "\n255\n";
    bytes.reserve(bytes.size() + static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height));
    for (int y = 0; y < image.height; ++y)
        bytes.append(reinterpret_cast<const char*>(image.row(y)), static_cast<std::size_t>(image.width));
    if (auto r = write_file_atomically(path, bytes); !r) return make_error(path + ": write failed: " + r.message());
    return {};
}

}  // namespace teleaid
