// PSF console fonts, plain or gzip'd (display/font.hpp): any bytes give a font or an error,
// never a crash; a loaded font draws text.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "teleaid/display/font.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    teleaid::fuzz::MemFile file(data, size);
    if (!file.ok()) return 0;
    auto font = teleaid::Font::load_psf(file.path());
    if (!font.ok()) return 0;
    if (font->width() <= 0 || font->height() <= 0) __builtin_trap();
    // Every glyph lookup stays inside the font (ASan would see it otherwise).
    const std::string sample = "teleaid \xc2\xb0 \xe2\x96\xb2 ?";
    for (std::size_t i = 0; i < sample.size();) {
        const std::uint8_t* g = font->glyph(teleaid::next_code_point(sample, i));
        volatile std::uint8_t sink = g[static_cast<std::size_t>(font->height() * font->bytes_per_row()) - 1];
        (void)sink;
    }
    return 0;
}
