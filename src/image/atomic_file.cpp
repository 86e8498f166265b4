#include "teleaid/image/atomic_file.hpp"

#include "teleaid/image/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace teleaid {
namespace {

std::string failure(const std::string& file, const char* step, int err) {
    return file + ": " + step + ": " + std::strerror(err);
}

// Retries short writes and EINTR.
bool write_all(int fd, std::string_view data) {
    while (!data.empty()) {
        const ssize_t n = ::write(fd, data.data(), data.size());
        if (n < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        data.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
}

}  // namespace

Result<void> write_file_atomically(const std::string& path, std::string_view contents, unsigned permissions) {
    const auto slash = path.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
    if (base.empty()) return make_error(path + ": not a file name");
    const std::string tmp =
        (slash == std::string::npos ? std::string() : path.substr(0, slash + 1)) + "." + base + ".tmp";

    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0) return make_error(failure(tmp, "cannot create", errno));
    if (permissions != 0 && ::fchmod(fd, static_cast<mode_t>(permissions)) != 0) {
        const int err = errno;
        ::close(fd);
        ::unlink(tmp.c_str());
        return make_error(failure(tmp, "cannot set its permissions", err));
    }
    if (!write_all(fd, contents)) {
        const int err = errno;
        ::close(fd);
        ::unlink(tmp.c_str());
        return make_error(failure(tmp, "write failed", err));
    }
    if (::fsync(fd) != 0) {
        const int err = errno;
        ::close(fd);
        ::unlink(tmp.c_str());
        return make_error(failure(tmp, "fsync failed", err));
    }
    if (::close(fd) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        return make_error(failure(tmp, "close failed", err));
    }
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        return make_error(failure(path, "cannot rename the new version into place", err));
    }
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0) return make_error(failure(dir, "cannot open the directory to fsync it", errno));
    const int rc = ::fsync(dfd);
    const int err = errno;
    ::close(dfd);
    // Some filesystems refuse fsync on directories (EINVAL); the rename is done all the same.
    if (rc != 0 && err != EINVAL) return make_error(failure(dir, "directory fsync failed", err));
    return {};
}

Result<std::string> read_whole_file(const std::string& path) { return read_input_file(path, 1u << 20, "file"); }

}  // namespace teleaid
