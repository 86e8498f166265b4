// Bitmap fonts for the text region: Linux console PSF fonts (PSF1 and PSF2, plain or gzip'd,
// with their Unicode tables) and, where no font file can be read, the built-in 5×7 font of
// image/draw.hpp scaled up. Text is UTF-8; characters the font lacks draw as '?'.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "teleaid/display/canvas.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

class Font {
public:
    // Reads a PSF1/PSF2 font, gzip'd or not. Errors name the file and say what is wrong.
    static Result<Font> load_psf(const std::string& path);
    // The built-in 5×7 font, each font pixel `scale` × `scale` screen pixels, with a degree sign.
    static Font builtin(int scale);
    // load_psf(path), or builtin(fallback_scale) with a warning logged naming the file.
    static Font load_or_builtin(const std::string& path, int fallback_scale);

    int width() const { return width_; }                   // cell width in pixels (every glyph is one cell)
    int height() const { return height_; }                 // cell height: the line height
    const std::string& source() const { return source_; }  // the file, or "built-in 5x7"
    bool is_builtin() const { return builtin_; }

    // The glyph for a code point: height() rows of bytes_per_row() bytes, MSB = leftmost.
    const std::uint8_t* glyph(char32_t code_point) const;
    int bytes_per_row() const { return (width_ + 7) / 8; }
    // Width in pixels of a UTF-8 string (cells × width()).
    int text_width(std::string_view utf8) const;

private:
    int width_ = 0;
    int height_ = 0;
    int glyph_count_ = 0;
    std::vector<std::uint8_t> bitmaps_;
    std::array<std::uint16_t, 256> latin1_{};  // code point < 256 → glyph index
    std::uint16_t replacement_ = 0;            // glyph index of '?'
    std::string source_;
    bool builtin_ = false;
};

// Decodes one UTF-8 code point from `s` at `i` (advancing i); malformed bytes give U+FFFD.
char32_t next_code_point(std::string_view s, std::size_t& i);

struct TextStyle {
    std::uint32_t foreground = 0;
    bool has_background = false;  // fill each cell's background
    std::uint32_t background = 0;
    bool has_outline = false;  // a one-pixel dark outline around each glyph stroke (text over video)
    std::uint32_t outline = 0;
};

// Draws text with its cell's top-left at (x, y); returns the x after the last cell. Clipped
// to the canvas.
int draw_text(Canvas& canvas, const Font& font, int x, int y, std::string_view utf8, const TextStyle& style);

}  // namespace teleaid
