// Opening the files teleaid reads (configs, goals, recordings, fonts, scripts) so that no path
// can hang or surprise it: the open is non-blocking (a FIFO or a device node would otherwise
// block start-up with every signal masked), and anything that is not a regular file is refused
// at once with a message naming it. The descriptor is switched back to blocking reads after the
// check (a regular file never blocks anyway).
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>

#include "teleaid/result.hpp"

namespace teleaid {

// A read-only, close-on-exec descriptor of the regular file `path` (`what` names the file's
// role in messages, e.g. "config"). The caller closes it.
Result<int> open_input_file(const std::string& path, const char* what = "file");

// The same as a stdio stream ("rb").
Result<std::FILE*> fopen_input_file(const std::string& path, const char* what = "file");

// The whole file, refused when larger than `max_bytes` ("PATH: larger than N KiB/MiB ...").
Result<std::string> read_input_file(const std::string& path, std::size_t max_bytes, const char* what = "file");

}  // namespace teleaid
