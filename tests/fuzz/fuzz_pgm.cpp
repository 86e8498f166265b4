// PGM images (image/pgm.hpp): parse_pgm on any bytes gives an image or an error, never a crash.
#include <cstdint>

#include "fuzz_support.hpp"
#include "teleaid/image/pgm.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto image = teleaid::parse_pgm(teleaid::fuzz::text_of(data, size), "fuzz.pgm");
    if (image.ok() && (image->width() <= 0 || image->height() <= 0)) __builtin_trap();
    return 0;
}
