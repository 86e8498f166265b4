#include "teleaid/image/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace teleaid {
namespace {

const char* kind_of(mode_t mode) {
    if (S_ISDIR(mode)) return "a directory";
    if (S_ISFIFO(mode)) return "a FIFO";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISSOCK(mode)) return "a socket";
    return "not a regular file";
}

std::string size_text(std::size_t bytes) {
    if (bytes >= (1u << 20) && bytes % (1u << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
    if (bytes >= 1024 && bytes % 1024 == 0) return std::to_string(bytes >> 10) + " KiB";
    return std::to_string(bytes) + " bytes";
}

// "cannot open: ..." for a plain file, "cannot open the config: ..." for one with a role.
std::string failed(const std::string& path, const char* step, const char* what, int err) {
    const bool plain = std::strcmp(what, "file") == 0;
    return path + ": " + step + (plain ? "" : " the ") + (plain ? "" : what) + ": " + std::strerror(err);
}

}  // namespace

Result<int> open_input_file(const std::string& path, const char* what) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) return make_error(failed(path, "cannot open", what, errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        const int err = errno;
        ::close(fd);
        return make_error(failed(path, "cannot stat", what, err));
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        return make_error(path + ": " + kind_of(st.st_mode) + ": refused (a regular file is needed)");
    }
    const int flags = ::fcntl(fd, F_GETFL);
    if (flags >= 0) (void)::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    return fd;
}

Result<std::FILE*> fopen_input_file(const std::string& path, const char* what) {
    Result<int> fd = open_input_file(path, what);
    if (!fd) return fd.error();
    std::FILE* f = ::fdopen(*fd, "rb");
    if (!f) {
        const int err = errno;
        ::close(*fd);
        return make_error(failed(path, "cannot open", what, err));
    }
    return f;
}

Result<std::string> read_input_file(const std::string& path, std::size_t max_bytes, const char* what) {
    Result<int> opened = open_input_file(path, what);
    if (!opened) return opened.error();
    const int fd = *opened;
    std::string text;
    char buf[16384];
    for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            ::close(fd);
            return make_error(failed(path, "cannot read", what, err));
        }
        if (n == 0) break;
        if (text.size() + static_cast<std::size_t>(n) > max_bytes) {
            ::close(fd);
            return make_error(path + ": larger than " + size_text(max_bytes) + ", not a teleaid " + what);
        }
        text.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    return text;
}

}  // namespace teleaid
