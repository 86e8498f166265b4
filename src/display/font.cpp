// PSF console fonts (the formats of Linux's kbd: PSF1 from 1992, PSF2 with any cell size and a
// UTF-8 Unicode table) read through zlib, which reads plain files transparently too.
#include "teleaid/display/font.hpp"

#include <cerrno>
#include <cstring>

#include <unistd.h>

#include <spdlog/spdlog.h>
#include <zlib.h>

#include "teleaid/image/draw.hpp"
#include "teleaid/image/input_file.hpp"
#include "teleaid/image/rgb_image.hpp"

namespace teleaid {

namespace {

constexpr std::uint8_t kPsf1Magic[2] = {0x36, 0x04};
constexpr std::uint8_t kPsf2Magic[4] = {0x72, 0xb5, 0x4a, 0x86};
constexpr int kPsf1Mode512 = 0x01;
constexpr int kPsf1ModeHasTab = 0x02;
constexpr int kPsf1ModeSeq = 0x04;
constexpr std::uint32_t kPsf2HasUnicodeTable = 0x01;
constexpr std::size_t kMaxFontBytes = 16u << 20;

Result<std::vector<std::uint8_t>> read_gz(const std::string& path) {
    Result<int> fd = open_input_file(path, "console font");
    if (!fd) return fd.error();
    gzFile f = gzdopen(*fd, "rb");
    if (!f) {
        ::close(*fd);
        return make_error(path + ": cannot open font: " + std::strerror(errno ? errno : ENOMEM));
    }
    std::vector<std::uint8_t> out;
    std::uint8_t buf[16384];
    for (;;) {
        const int n = gzread(f, buf, sizeof buf);
        if (n < 0) {
            int code = 0;
            const std::string msg = gzerror(f, &code);
            gzclose(f);
            return make_error(path + ": cannot read font: " + msg);
        }
        if (n == 0) break;
        out.insert(out.end(), buf, buf + n);
        if (out.size() > kMaxFontBytes) {
            gzclose(f);
            return make_error(path + ": not a console font (larger than 16 MiB)");
        }
    }
    gzclose(f);
    return out;
}

std::uint32_t le32(const std::uint8_t* p) {
    return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

}  // namespace

char32_t next_code_point(std::string_view s, std::size_t& i) {
    const auto b0 = static_cast<unsigned char>(s[i++]);
    if (b0 < 0x80) return b0;
    int extra = 0;
    char32_t cp = 0;
    if ((b0 & 0xE0) == 0xC0)
        extra = 1, cp = b0 & 0x1F;
    else if ((b0 & 0xF0) == 0xE0)
        extra = 2, cp = b0 & 0x0F;
    else if ((b0 & 0xF8) == 0xF0)
        extra = 3, cp = b0 & 0x07;
    else
        return 0xFFFD;
    for (int k = 0; k < extra; ++k) {
        if (i >= s.size() || (static_cast<unsigned char>(s[i]) & 0xC0) != 0x80) return 0xFFFD;
        cp = (cp << 6) | (static_cast<unsigned char>(s[i++]) & 0x3F);
    }
    return cp;
}

Result<Font> Font::load_psf(const std::string& path) {
    auto bytes = read_gz(path);
    if (!bytes) return bytes.error();
    const std::vector<std::uint8_t>& d = *bytes;
    Font font;
    font.source_ = path;
    std::size_t glyph_bytes = 0, table = 0;
    bool has_table = false, psf2 = false;
    if (d.size() >= 4 && std::memcmp(d.data(), kPsf1Magic, 2) == 0) {
        const int mode = d[2];
        font.height_ = d[3];
        font.width_ = 8;
        font.glyph_count_ = (mode & kPsf1Mode512) ? 512 : 256;
        glyph_bytes = font.height_;
        has_table = (mode & (kPsf1ModeHasTab | kPsf1ModeSeq)) != 0;
        table = 4 + glyph_bytes * font.glyph_count_;
        font.bitmaps_.assign(d.begin() + 4, d.begin() + static_cast<std::ptrdiff_t>(std::min(table, d.size())));
    } else if (d.size() >= 32 && std::memcmp(d.data(), kPsf2Magic, 4) == 0) {
        psf2 = true;
        const std::uint32_t header = le32(&d[8]), flags = le32(&d[12]), count = le32(&d[16]);
        const std::uint32_t charsize = le32(&d[20]), height = le32(&d[24]), width = le32(&d[28]);
        if (width == 0 || height == 0 || width > 64 || height > 128 || count == 0 || count > 65535 ||
            charsize != height * ((width + 7) / 8) || header < 32)
            return make_error(path + ": PSF2 header makes no sense (" + std::to_string(width) + "x" +
                              std::to_string(height) + ", " + std::to_string(count) + " glyphs)");
        font.width_ = static_cast<int>(width);
        font.height_ = static_cast<int>(height);
        font.glyph_count_ = static_cast<int>(count);
        glyph_bytes = charsize;
        has_table = (flags & kPsf2HasUnicodeTable) != 0;
        table = header + glyph_bytes * count;
        if (table <= d.size()) font.bitmaps_.assign(d.begin() + header, d.begin() + static_cast<std::ptrdiff_t>(table));
    } else {
        return make_error(path + ": not a PSF console font (bad magic number)");
    }
    if (font.height_ <= 0 || table > d.size())
        return make_error(path + ": truncated font (" + std::to_string(d.size()) + " bytes, glyphs need " +
                          std::to_string(table) + ")");

    // Code points below 256 → glyphs. Without a table, glyph i is code point i.
    font.latin1_.fill(0xFFFF);
    if (!has_table) {
        for (int c = 0; c < 256 && c < font.glyph_count_; ++c) font.latin1_[c] = static_cast<std::uint16_t>(c);
    } else if (!psf2) {
        std::size_t p = table;
        for (int g = 0; g < font.glyph_count_ && p + 1 < d.size(); ++g) {
            bool in_sequence = false;
            while (p + 1 < d.size()) {
                const unsigned v = d[p] | d[p + 1] << 8;
                p += 2;
                if (v == 0xFFFF) break;
                if (v == 0xFFFE)
                    in_sequence = true;
                else if (!in_sequence && v < 256 && font.latin1_[v] == 0xFFFF)
                    font.latin1_[v] = static_cast<std::uint16_t>(g);
            }
        }
    } else {
        std::size_t p = table;
        const std::string_view s(reinterpret_cast<const char*>(d.data()), d.size());
        for (int g = 0; g < font.glyph_count_ && p < d.size(); ++g) {
            bool in_sequence = false;
            while (p < d.size()) {
                if (d[p] == 0xFF) {
                    ++p;
                    break;
                }
                if (d[p] == 0xFE) {
                    in_sequence = true;
                    ++p;
                    continue;
                }
                const char32_t cp = next_code_point(s, p);
                if (!in_sequence && cp < 256 && font.latin1_[cp] == 0xFFFF)
                    font.latin1_[cp] = static_cast<std::uint16_t>(g);
            }
        }
    }
    if (font.latin1_['?'] == 0xFFFF || font.latin1_['0'] == 0xFFFF)
        return make_error(path + ": font has no ASCII digits or '?'");
    font.replacement_ = font.latin1_['?'];
    for (auto& g : font.latin1_)
        if (g == 0xFFFF) g = font.replacement_;
    return font;
}

Font Font::builtin(int scale) {
    scale = std::max(1, std::min(scale, 8));
    Font font;
    font.builtin_ = true;
    font.source_ = "built-in 5x7";
    font.width_ = kFontAdvance * scale;
    font.height_ = kFontLineHeight * scale;
    font.glyph_count_ = 96;  // ASCII 32..126 and a degree sign
    const int bpr = font.bytes_per_row();
    font.bitmaps_.assign(static_cast<std::size_t>(font.glyph_count_) * bpr * font.height_, 0);
    RgbImage cell(font.width_, font.height_);
    for (int g = 0; g < 95; ++g) {
        std::fill(cell.rgb.begin(), cell.rgb.end(), 0);
        const char ch = static_cast<char>(32 + g);
        teleaid::draw_text(cell, 0, 0, std::string_view(&ch, 1), Rgb{255, 255, 255}, scale);
        std::uint8_t* out = font.bitmaps_.data() + static_cast<std::size_t>(g) * bpr * font.height_;
        for (int y = 0; y < font.height_; ++y)
            for (int x = 0; x < font.width_; ++x)
                if (cell.at(x, y)[0]) out[y * bpr + x / 8] |= static_cast<std::uint8_t>(0x80 >> (x % 8));
    }
    // '°': a 3×3 ring in the top-left of the 5×7 cell.
    constexpr std::uint8_t kDegree[3] = {0b010, 0b101, 0b010};
    std::uint8_t* out = font.bitmaps_.data() + static_cast<std::size_t>(95) * bpr * font.height_;
    for (int gy = 0; gy < 3; ++gy)
        for (int gx = 0; gx < 3; ++gx)
            if (kDegree[gy] & (0b100 >> gx))
                for (int y = gy * scale; y < (gy + 1) * scale; ++y)
                    for (int x = (gx + 1) * scale; x < (gx + 2) * scale; ++x)
                        out[y * bpr + x / 8] |= static_cast<std::uint8_t>(0x80 >> (x % 8));
    font.replacement_ = '?' - 32;
    font.latin1_.fill(font.replacement_);
    for (int c = 32; c < 127; ++c) font.latin1_[c] = static_cast<std::uint16_t>(c - 32);
    font.latin1_[0xB0] = 95;
    return font;
}

Font Font::load_or_builtin(const std::string& path, int fallback_scale) {
    auto f = load_psf(path);
    if (f) return std::move(f).value();
    spdlog::warn("display: {}; using the built-in 5x7 font scaled {}x (install console-setup-linux for {})",
                 f.message(), fallback_scale, path);
    return builtin(fallback_scale);
}

const std::uint8_t* Font::glyph(char32_t cp) const {
    const std::uint16_t g = cp < 256 ? latin1_[cp] : replacement_;
    return bitmaps_.data() + static_cast<std::size_t>(g) * bytes_per_row() * height_;
}

int Font::text_width(std::string_view utf8) const {
    int cells = 0;
    for (std::size_t i = 0; i < utf8.size();) {
        next_code_point(utf8, i);
        ++cells;
    }
    return cells * width_;
}

int draw_text(Canvas& canvas, const Font& font, int x, int y, std::string_view utf8, const TextStyle& style) {
    const int w = font.width(), h = font.height(), bpr = font.bytes_per_row();
    for (std::size_t i = 0; i < utf8.size();) {
        const char32_t cp = next_code_point(utf8, i);
        const Rect cell{x, y, w, h};
        if (!intersect(cell, canvas.clip()).empty()) {
            const std::uint8_t* g = font.glyph(cp);
            auto bit = [&](int gx, int gy) {
                return gx >= 0 && gy >= 0 && gx < w && gy < h && (g[gy * bpr + gx / 8] & (0x80 >> (gx % 8)));
            };
            if (style.has_background) canvas.fill_rect(cell, style.background);
            if (style.has_outline)
                for (int gy = -1; gy <= h; ++gy)
                    for (int gx = -1; gx <= w; ++gx)
                        if (!bit(gx, gy) &&
                            (bit(gx - 1, gy) || bit(gx + 1, gy) || bit(gx, gy - 1) || bit(gx, gy + 1) ||
                             bit(gx - 1, gy - 1) || bit(gx + 1, gy + 1) || bit(gx - 1, gy + 1) || bit(gx + 1, gy - 1)))
                            canvas.put(x + gx, y + gy, style.outline);
            canvas.fill_mask(x, y, g, bpr, w, h, style.foreground);
        }
        x += w;
    }
    return x;
}

}  // namespace teleaid
