// Y4M recordings (image/y4m.hpp): the header and every frame of a damaged file (bad FRAME
// marker, chroma cut short, garbage between frames, end of file in a frame header) end in an
// error naming the frame, never a crash; rewind() and a second pass too.
#include <cstdint>

#include "fuzz_support.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/image/y4m.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    teleaid::fuzz::MemFile file(data, size);
    if (!file.ok()) return 0;
    auto reader = teleaid::Y4mReader::open(file.path());
    if (!reader) return 0;
    teleaid::Y4mReader& r = **reader;
    const auto& h = r.header();
    // A frame bigger than the input cannot be read anyway; do not allocate it.
    if (static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height) > size) return 0;
    teleaid::Image luma(h.width, h.height);
    for (int pass = 0; pass < 2; ++pass) {
        for (int i = 0; i < 64; ++i) {
            const auto got = r.read_frame(luma.mutable_view());
            if (!got.ok() || !*got) break;
        }
        if (!r.rewind().ok()) break;
    }
    return 0;
}
