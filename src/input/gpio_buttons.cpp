#include "teleaid/input/gpio_buttons.hpp"

#include <dirent.h>
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <utility>

#include <gpiod.h>
#include <spdlog/spdlog.h>

#include "teleaid/image/frame.hpp"

namespace teleaid {
namespace {

constexpr std::int64_t kFirstRetryNs = 1'000'000'000;
constexpr std::int64_t kMaxRetryNs = 30'000'000'000;
constexpr int kEventsPerRead = 16;
// The kernel's own "not supported" (ENOTSUPP, not in userspace headers) as returned for bias.
constexpr int kKernelEnotsupp = 524;

std::string available_chips() {
    std::string list;
    if (DIR* d = ::opendir("/dev")) {
        std::vector<std::string> names;
        while (const dirent* e = ::readdir(d))
            if (std::strncmp(e->d_name, "gpiochip", 8) == 0) names.emplace_back(e->d_name);
        ::closedir(d);
        std::sort(names.begin(), names.end());
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    }
    return list.empty() ? "none: no /dev/gpiochip* exists" : list;
}

bool all_digits(const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::int64_t to_ns(const timespec& ts) { return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec; }

}  // namespace

GpioButtons::GpioButtons(GpioOptions options, ButtonMap map)
    : options_(std::move(options)), map_(std::move(map)), debouncer_(options_.debounce, map_.waits_for_long()) {
    for (int i = 0; i < map_.size(); ++i) {
        const auto& b = map_.bindings()[static_cast<std::size_t>(i)];
        if (!b.line.empty()) lines_.push_back({i, b.line, nullptr, -1, "not requested yet"});
    }
    edges_.reserve(64);
    presses_.reserve(16);
}

GpioButtons::~GpioButtons() { stop(); }

std::string GpioButtons::describe() const {
    return "GPIO buttons on " + options_.chip + " (" + std::to_string(lines_requested()) + " of " +
           std::to_string(lines_bound()) + " lines)";
}

int GpioButtons::lines_bound() const { return static_cast<int>(lines_.size()); }

int GpioButtons::lines_requested() const {
    return static_cast<int>(std::count_if(lines_.begin(), lines_.end(), [](const Line& l) { return l.handle; }));
}

Result<void> GpioButtons::open_chip() {
    if (chip_) return {};
    errno = 0;
    chip_ = ::gpiod_chip_open_lookup(options_.chip.c_str());
    if (!chip_) {
        const int err = errno ? errno : ENOENT;
        return make_error("GPIO chip '" + options_.chip + "': cannot open (" + std::strerror(err) +
                          "); available chips: " + available_chips());
    }
    return {};
}

void GpioButtons::release_line(Line& l) {
    if (l.handle) ::gpiod_line_release(l.handle);
    l.handle = nullptr;
    l.fd = -1;
}

void GpioButtons::close_chip() {
    for (Line& l : lines_) {
        release_line(l);
        l.problem = "chip closed";
    }
    if (chip_) ::gpiod_chip_close(chip_);
    chip_ = nullptr;
}

Result<void> GpioButtons::request_line(Line& l) {
    const std::string where = "GPIO " + options_.chip + " line '" + l.name + "'";
    gpiod_line* line = nullptr;
    errno = 0;
    if (all_digits(l.name)) {
        const unsigned long offset = std::strtoul(l.name.c_str(), nullptr, 10);
        const unsigned int count = ::gpiod_chip_num_lines(chip_);
        if (offset >= count)
            return make_error(where + ": no such offset, the chip has " + std::to_string(count) + " lines");
        line = ::gpiod_chip_get_line(chip_, static_cast<unsigned int>(offset));
    } else {
        line = ::gpiod_chip_find_line(chip_, l.name.c_str());
        if (!line && (errno == 0 || errno == ENOENT)) return make_error(where + ": no line of that name on the chip");
    }
    if (!line) return make_error(where + ": " + std::strerror(errno));

    int flags = options_.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    gpiod_line_request_config config{options_.consumer.c_str(), GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES,
                                     flags | (options_.pull_up ? GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP : 0)};
    int rc = ::gpiod_line_request(line, &config, 0);
    if (rc < 0 && options_.pull_up && (errno == EINVAL || errno == EOPNOTSUPP || errno == kKernelEnotsupp)) {
        // Kernels before 5.5 and chips without bias control refuse the flag: external pull-ups.
        if (!warned_no_bias_)
            spdlog::warn("{}: pull-up bias not supported ({}); relying on external pull-ups", where,
                         std::strerror(errno));
        warned_no_bias_ = true;
        config.flags = flags;
        rc = ::gpiod_line_request(line, &config, 0);
    }
    if (rc < 0) {
        const int err = errno;
        if (err == EBUSY) {
            std::string holder;
            if (::gpiod_line_update(line) == 0 && ::gpiod_line_consumer(line))
                holder = std::string(" by '") + ::gpiod_line_consumer(line) + "'";
            return make_error(where + ": busy, held" + (holder.empty() ? " by another program" : holder) + " (" +
                              std::strerror(err) + ")");
        }
        return make_error(where + ": cannot request edge events: " + std::strerror(err));
    }
    l.fd = ::gpiod_line_event_get_fd(line);
    if (l.fd < 0) {
        const int err = errno;
        ::gpiod_line_release(line);
        return make_error(where + ": no event fd: " + std::strerror(err));
    }
    l.handle = line;
    // A button already held at start counts from its release, not as a press.
    const int value = ::gpiod_line_get_value(line);
    if (value > 0) debouncer_.hold_without_press(l.binding, monotonic_ns());
    return {};
}

std::string GpioButtons::retry(std::int64_t now_ns) {
    std::string problems;
    if (auto r = open_chip(); !r) {
        chip_problem_ = r.message();
        problems = chip_problem_;
    } else {
        chip_problem_.clear();
        for (Line& l : lines_) {
            if (l.handle) continue;
            if (auto lr = request_line(l); !lr) {
                l.problem = lr.message();
                problems += (problems.empty() ? "" : "; ") + l.problem;
            } else {
                if (!l.problem.empty() && !last_reported_.empty())
                    spdlog::info("GPIO {} line '{}': requested", options_.chip, l.name);
                l.problem.clear();
            }
        }
    }
    if (problems.empty()) {
        retry_interval_ns_ = 0;
    } else {
        retry_interval_ns_ = retry_interval_ns_ ? std::min(retry_interval_ns_ * 2, kMaxRetryNs) : kFirstRetryNs;
        next_retry_ns_ = now_ns + retry_interval_ns_;
    }
    return problems;
}

void GpioButtons::report_retry(const std::string& problems) {
    if (problems == last_reported_) return;
    if (problems.empty())
        spdlog::info("{}: all lines working", describe());
    else
        spdlog::warn("{}: {} (retrying)", describe(), problems);
    last_reported_ = problems;
}

Result<void> GpioButtons::start() {
    stop();
    started_ = true;
    if (!waker_.valid()) return make_error(describe() + ": cannot create an eventfd: " + std::strerror(errno));
    retry_interval_ns_ = 0;
    const std::string problems = retry(monotonic_ns());
    last_reported_ = problems;  // returned to the caller, who reports it
    if (!problems.empty()) return make_error(problems + "; retrying from the input thread");
    return {};
}

void GpioButtons::stop() {
    close_chip();
    started_ = false;
}

Result<WaitStatus> GpioButtons::wait(int timeout_ms, std::vector<CommandEvent>& out) {
    if (!started_) return make_error(describe() + ": wait() before start()");
    if (waker_.drain()) return WaitStatus::kWoken;
    std::int64_t now = monotonic_ns();
    if (retry_interval_ns_ && now >= next_retry_ns_) report_retry(retry(now));

    // Wait no longer than the caller allows, the debouncer needs, or the next retry is due.
    std::int64_t until = timeout_ms < 0 ? std::numeric_limits<std::int64_t>::max()
                                        : now + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    if (const auto d = debouncer_.next_deadline_ns()) until = std::min(until, *d);
    if (retry_interval_ns_) until = std::min(until, next_retry_ns_);
    const int poll_ms =
        until == std::numeric_limits<std::int64_t>::max()
            ? -1
            : static_cast<int>(std::clamp<std::int64_t>((until - now + 999'999) / 1'000'000, 0, 1 << 30));

    pollfd fds[1 + 64];
    int nfds = 0;
    fds[nfds++] = {waker_.fd(), POLLIN, 0};
    for (const Line& l : lines_)
        if (l.handle && nfds < static_cast<int>(std::size(fds))) fds[nfds++] = {l.fd, POLLIN | POLLPRI, 0};

    const int r = ::poll(fds, static_cast<nfds_t>(nfds), poll_ms);
    if (r < 0) {
        if (errno == EINTR) return WaitStatus::kTimeout;  // a signal: the caller looks at its flags
        return make_error(describe() + ": poll: " + std::strerror(errno));
    }
    if (fds[0].revents & POLLIN) {
        waker_.drain();
        return WaitStatus::kWoken;
    }

    std::string failures;
    edges_.clear();
    now = monotonic_ns();
    int fi = 1;
    for (Line& l : lines_) {
        if (!l.handle) continue;
        const short revents = fds[fi++].revents;
        if (!revents) continue;
        gpiod_line_event events[kEventsPerRead];
        const int n =
            (revents & (POLLIN | POLLPRI)) ? ::gpiod_line_event_read_multiple(l.handle, events, kEventsPerRead) : -1;
        if (n < 0) {
            const int err = (revents & (POLLERR | POLLHUP)) && !(revents & POLLIN) ? ENODEV : errno;
            if (err == EINTR || err == EAGAIN) continue;
            l.problem =
                "GPIO " + options_.chip + " line '" + l.name + "': reading events failed: " + std::strerror(err);
            failures += (failures.empty() ? "" : "; ") + l.problem;
            release_line(l);
            continue;
        }
        for (int i = 0; i < n; ++i) {
            std::int64_t t = to_ns(events[i].ts);
            // Kernels before 5.7 stamp with CLOCK_REALTIME: take the time of reading instead.
            if (t > now + 1'000'000'000 || t < now - 60'000'000'000) t = now;
            const bool active = events[i].event_type == GPIOD_LINE_EVENT_RISING_EDGE;
            // One line per edge at debug level: the raw material to check the debounce against.
            spdlog::debug("gpio: line '{}' {} at {} ns", l.name, active ? "active" : "inactive", t);
            edges_.push_back({l.binding, active, t});
        }
    }
    // Lines were read one after the other: merge their edges by time (insertion sort: stable,
    // allocation-free, a few edges).
    for (std::size_t i = 1; i < edges_.size(); ++i)
        for (std::size_t j = i; j > 0 && edges_[j].time_ns < edges_[j - 1].time_ns; --j)
            std::swap(edges_[j], edges_[j - 1]);
    const std::size_t before = out.size();
    presses_.clear();
    for (const RawEdge& e : edges_) debouncer_.feed(e, presses_);
    debouncer_.advance(now, presses_);
    for (const Press& p : presses_) out.push_back({map_.command_for(p), p.time_ns});

    if (!failures.empty()) {
        // A line that fails to read usually means the chip went away: reopen everything.
        close_chip();
        retry_interval_ns_ = kFirstRetryNs;
        next_retry_ns_ = now + retry_interval_ns_;
        last_reported_ = failures;
        return make_error(failures + "; retrying");
    }
    return out.size() > before ? WaitStatus::kCommands : WaitStatus::kTimeout;
}

}  // namespace teleaid
