// Binary PGM (P5) still images, 8-bit: maxval 1..255 is accepted and values are used as stored;
// 16-bit PGM (maxval > 255) is refused with a message.
#pragma once

#include <string>

#include "teleaid/image/image.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// Reads a P5 file. Truncated, oversized (beyond kMaxImagePixels) or malformed files give an
// error naming the file and what is wrong; nothing is partially returned.
Result<Image> read_pgm(const std::string& path);
// Parses P5 bytes already in memory; `name` is used in error messages.
Result<Image> parse_pgm(const std::string& bytes, const std::string& name);
// Writes a P5 file atomically (temporary file, then rename).
Result<void> write_pgm(const std::string& path, ImageView image);

// Upper bound on pixels accepted from a file header (guards against absurd allocations).
inline constexpr long long kMaxImagePixels = 8192LL * 8192LL;

}  // namespace teleaid
