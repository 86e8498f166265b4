#include "teleaid/input/command_source.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>

namespace teleaid {

Waker::Waker() : fd_(eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {}

Waker::~Waker() {
    if (fd_ >= 0) ::close(fd_);
}

void Waker::wake() {
    if (fd_ < 0) return;
    const std::uint64_t one = 1;
    // Full counter (EAGAIN) means a wake is already pending: nothing is lost.
    while (::write(fd_, &one, sizeof one) < 0 && errno == EINTR) {}
}

bool Waker::drain() {
    if (fd_ < 0) return false;
    std::uint64_t count = 0;
    ssize_t n;
    while ((n = ::read(fd_, &count, sizeof count)) < 0 && errno == EINTR) {}
    return n == static_cast<ssize_t>(sizeof count) && count > 0;
}

}  // namespace teleaid
