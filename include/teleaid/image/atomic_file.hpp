// Crash-safe file replacement: after a power cut or a SIGKILL at any moment the file holds
// either its old contents or the new ones, never a mix or nothing. The one writer of every file
// teleaid writes whole (goals, the state file, calibrations, PGM and PNG pictures, printable
// targets); here at the bottom so that every module can use it.
#pragma once

#include <string>
#include <string_view>

#include "teleaid/result.hpp"

namespace teleaid {

// Writes `contents` to the temporary file "<dir>/.<name>.tmp" (same directory, so the rename
// stays on one filesystem; opened with O_NOFOLLOW, so a planted symlink is not followed), fsyncs
// it, renames it over `path`, and fsyncs the directory so the rename itself is durable (a
// filesystem that refuses fsync on directories, EINVAL, is not an error). One writer per path at
// a time (the temporary name is fixed, so a writer killed midway leaves at most one stale
// temporary, which the next write replaces). Errors name the file and the step that failed,
// with strerror. `permissions`: 0 for 0644 less the umask; else exactly these bits (fchmod), for
// a file another user must read whatever the writer's umask (the metrics file).
Result<void> write_file_atomically(const std::string& path, std::string_view contents, unsigned permissions = 0);

// The whole file; errors name it.
Result<std::string> read_whole_file(const std::string& path);

}  // namespace teleaid
