#include "teleaid/input/keyboard_input.hpp"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

#include "teleaid/image/frame.hpp"

namespace teleaid {

KeyboardInput::KeyboardInput(std::string device, ButtonMap map) : device_(std::move(device)), map_(std::move(map)) {
    keys_.reserve(64);
}

KeyboardInput::~KeyboardInput() { stop(); }

std::string KeyboardInput::describe() const {
    return "keyboard " + (device_.empty() ? std::string("<stdin>") : device_);
}

Result<void> KeyboardInput::start() {
    stop();
    if (!waker_.valid()) return make_error(describe() + ": cannot create an eventfd: " + std::strerror(errno));
    if (device_.empty()) {
        fd_ = STDIN_FILENO;
        owns_fd_ = false;
    } else {
        // Non-blocking: a FIFO without a writer must not hang start-up (reads wait in poll()).
        fd_ = ::open(device_.c_str(), O_RDONLY | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
        if (fd_ < 0) return make_error(device_ + ": cannot open the keyboard terminal: " + std::strerror(errno));
        owns_fd_ = true;
        if (const int flags = ::fcntl(fd_, F_GETFL); flags >= 0) (void)::fcntl(fd_, F_SETFL, flags & ~O_NONBLOCK);
    }
    eof_ = false;
    if (::isatty(fd_)) {
        if (::tcgetattr(fd_, &saved_) != 0) return make_error(describe() + ": tcgetattr: " + std::strerror(errno));
        termios raw = saved_;
        // Keys one by one, not echoed; ISIG stays so Ctrl-C still stops the program.
        raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO | ECHONL | IEXTEN);
        raw.c_iflag &= ~static_cast<tcflag_t>(IXON | ICRNL | INLCR | IGNCR);
        raw.c_cc[VMIN] = 1;
        raw.c_cc[VTIME] = 0;
        if (::tcsetattr(fd_, TCSANOW, &raw) != 0)
            return make_error(describe() + ": tcsetattr: " + std::strerror(errno));
        restore_ = true;
    }
    return {};
}

void KeyboardInput::stop() {
    if (restore_ && fd_ >= 0 && ::tcsetattr(fd_, TCSANOW, &saved_) != 0)
        spdlog::warn("{}: cannot restore the terminal: {}", describe(), std::strerror(errno));
    restore_ = false;
    if (owns_fd_ && fd_ >= 0) ::close(fd_);
    fd_ = -1;
    owns_fd_ = false;
}

void KeyboardInput::decode_keys(const unsigned char* bytes, std::size_t n, std::vector<int>& keys) {
    for (std::size_t i = 0; i < n; ++i) {
        // ESC [ A..D (or ESC O A..D in application mode): the arrow keys.
        if (bytes[i] == 0x1b && i + 2 < n && (bytes[i + 1] == '[' || bytes[i + 1] == 'O') && bytes[i + 2] >= 'A' &&
            bytes[i + 2] <= 'D') {
            keys.push_back(kKeyUp + (bytes[i + 2] - 'A'));
            i += 2;
        } else if (bytes[i] == '\n') {
            keys.push_back('\r');  // enter, whatever the terminal sends for it
        } else {
            keys.push_back(bytes[i]);
        }
    }
}

Result<WaitStatus> KeyboardInput::wait(int timeout_ms, std::vector<CommandEvent>& out) {
    if (waker_.drain()) return WaitStatus::kWoken;
    if (eof_ || fd_ < 0) return WaitStatus::kEnd;
    pollfd fds[2] = {{fd_, POLLIN, 0}, {waker_.fd(), POLLIN, 0}};
    const int r = ::poll(fds, 2, timeout_ms);
    if (r < 0) {
        if (errno == EINTR) return WaitStatus::kTimeout;
        return make_error(describe() + ": poll: " + std::strerror(errno));
    }
    if (fds[1].revents & POLLIN) {
        waker_.drain();
        return WaitStatus::kWoken;
    }
    if (r == 0) return WaitStatus::kTimeout;
    unsigned char buf[64];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n < 0) {
        if (errno == EINTR || errno == EAGAIN) return WaitStatus::kTimeout;
        return make_error(describe() + ": read: " + std::strerror(errno));
    }
    if (n == 0) {
        eof_ = true;
        return WaitStatus::kEnd;
    }
    const std::int64_t now = monotonic_ns();
    keys_.clear();
    decode_keys(buf, static_cast<std::size_t>(n), keys_);
    const std::size_t before = out.size();
    for (const int k : keys_)
        if (const auto c = map_.command_for_key(k)) out.push_back({*c, now});
    return out.size() > before ? WaitStatus::kCommands : WaitStatus::kTimeout;
}

}  // namespace teleaid
