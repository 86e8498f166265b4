#include "teleaid/telemetry/udp_sender.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

#include "teleaid/telemetry/endpoint.hpp"

namespace teleaid::telemetry {

struct UdpSender::Channel {
    int fd = -1;
    std::string address, resolved;
    sockaddr_storage peer{};
    socklen_t peer_len = 0;
    bool connected = false;
    // Written by the sending thread only, read by any.
    std::atomic<std::uint64_t> sent{0}, dropped{0}, errors{0};
    std::atomic<int> last_errno{0};
    bool drop_logged = false, error_logged = false;  // the sending thread's

    ~Channel() {
        if (fd >= 0) ::close(fd);
    }
};

namespace {

struct Resolved {
    sockaddr_storage addr{};
    socklen_t len = 0;
    std::string numeric;
    bool multicast = false;
};

std::string describe(const TelemetryDestination& d) { return d.origin + ": \"" + d.address + "\""; }

Result<Resolved> resolve(const TelemetryDestination& d) {
    auto endpoint = parse_endpoint(d.address);
    if (!endpoint) return make_error(describe(d) + ": " + endpoint.message());
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_protocol = IPPROTO_UDP;
    hints.ai_flags = AI_NUMERICSERV;
    addrinfo* list = nullptr;
    const std::string port = std::to_string(endpoint->port);
    if (const int rc = ::getaddrinfo(endpoint->host.c_str(), port.c_str(), &hints, &list); rc != 0) {
        const std::string why = rc == EAI_SYSTEM ? std::strerror(errno) : ::gai_strerror(rc);
        return make_error(describe(d) + ": host '" + endpoint->host + "' does not resolve: " + why);
    }
    Resolved r;
    std::memcpy(&r.addr, list->ai_addr, list->ai_addrlen);
    r.len = list->ai_addrlen;
    ::freeaddrinfo(list);
    char host[NI_MAXHOST] = {}, serv[NI_MAXSERV] = {};
    if (::getnameinfo(reinterpret_cast<const sockaddr*>(&r.addr), r.len, host, sizeof host, serv, sizeof serv,
                      NI_NUMERICHOST | NI_NUMERICSERV) == 0)
        r.numeric =
            r.addr.ss_family == AF_INET6 ? "[" + std::string(host) + "]:" + serv : std::string(host) + ":" + serv;
    if (r.addr.ss_family == AF_INET) {
        const auto* a = reinterpret_cast<const sockaddr_in*>(&r.addr);
        r.multicast = IN_MULTICAST(ntohl(a->sin_addr.s_addr));
    } else if (r.addr.ss_family == AF_INET6) {
        const auto* a = reinterpret_cast<const sockaddr_in6*>(&r.addr);
        r.multicast = IN6_IS_ADDR_MULTICAST(&a->sin6_addr);
    }
    return r;
}

// A network that is not there (yet): worth trying again later, not a configuration error.
bool unreachable(int err) {
    return err == ENETUNREACH || err == EHOSTUNREACH || err == ENETDOWN || err == EHOSTDOWN || err == EADDRNOTAVAIL;
}

const char* sandbox_hint(int err) {
    return err == EAFNOSUPPORT || err == EPERM || err == EACCES
               ? " (under systemd the unit must allow it: see teleaid-telemetry.conf.example, "
                 "RestrictAddressFamilies= and IPAddressAllow=)"
               : "";
}

}  // namespace

Result<std::vector<std::string>> resolve_destinations(const TelemetryParams& params) {
    std::vector<std::string> out;
    for (const TelemetryDestination& d : params.destinations) {
        auto r = resolve(d);
        if (!r) return r.error();
        out.push_back(r->numeric);
    }
    return out;
}

UdpSender::UdpSender() = default;
UdpSender::~UdpSender() = default;

Result<std::unique_ptr<UdpSender>> UdpSender::open(const TelemetryParams& params) {
    if (params.destinations.empty()) return make_error("telemetry: enabled but no destination given");
    std::unique_ptr<UdpSender> s(new UdpSender());
    for (const TelemetryDestination& d : params.destinations) {
        auto r = resolve(d);
        if (!r) return r.error();
        auto ch = std::make_unique<Channel>();
        ch->address = d.address;
        ch->resolved = r->numeric;
        ch->peer = r->addr;
        ch->peer_len = r->len;
        ch->fd = ::socket(r->addr.ss_family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, IPPROTO_UDP);
        if (ch->fd < 0) {
            const int err = errno;
            return make_error(describe(d) + ": cannot open a UDP socket (" +
                              (r->addr.ss_family == AF_INET6 ? "AF_INET6" : "AF_INET") + "): " + std::strerror(err) +
                              sandbox_hint(err));
        }
        if (r->multicast) {
            const int ttl = params.multicast_ttl;
            const int rc = r->addr.ss_family == AF_INET6
                               ? ::setsockopt(ch->fd, IPPROTO_IPV6, IPV6_MULTICAST_HOPS, &ttl, sizeof ttl)
                               : ::setsockopt(ch->fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
            if (rc != 0) return make_error(describe(d) + ": cannot set the multicast TTL: " + std::strerror(errno));
        }
        if (::connect(ch->fd, reinterpret_cast<const sockaddr*>(&ch->peer), ch->peer_len) == 0) {
            ch->connected = true;
        } else if (const int err = errno; unreachable(err)) {
            // No route now (the link is not up yet): tried again with every datagram.
            spdlog::warn("telemetry: {} ({}): not reachable now: {}; trying again with every frame", d.address,
                         ch->resolved, std::strerror(err));
        } else {
            return make_error(describe(d) + ": cannot connect a UDP socket to " + ch->resolved + ": " +
                              std::strerror(err) + sandbox_hint(err));
        }
        s->channels_.push_back(std::move(ch));
    }
    return s;
}

std::unique_ptr<UdpSender> UdpSender::adopt(int fd, std::string name) {
    std::unique_ptr<UdpSender> s(new UdpSender());
    auto ch = std::make_unique<Channel>();
    ch->fd = fd;
    ch->address = name;
    ch->resolved = std::move(name);
    ch->connected = true;
    s->channels_.push_back(std::move(ch));
    return s;
}

std::size_t UdpSender::send(std::span<const char> datagram) noexcept {
    std::size_t delivered = 0;
    for (const auto& ch : channels_) {
        int err = 0;
        if (!ch->connected) {
            if (::connect(ch->fd, reinterpret_cast<const sockaddr*>(&ch->peer), ch->peer_len) == 0) {
                ch->connected = true;
                spdlog::info("telemetry: {} ({}): reachable, sending", ch->address, ch->resolved);
            } else {
                err = errno;
            }
        }
        if (ch->connected) {
            // MSG_DONTWAIT: never blocks, whatever the socket's own flags (an adopted one).
            const ssize_t n = ::send(ch->fd, datagram.data(), datagram.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
            if (n >= 0) {
                ch->sent.fetch_add(1, std::memory_order_relaxed);
                ++delivered;
                continue;
            }
            err = errno;
        }
        ch->last_errno.store(err, std::memory_order_relaxed);
        if (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS || err == EINTR) {
            ch->dropped.fetch_add(1, std::memory_order_relaxed);
            if (!ch->drop_logged) {
                ch->drop_logged = true;
                spdlog::warn(
                    "telemetry: {} ({}): socket buffer full, datagram dropped (drops are counted, "
                    "this is logged once)",
                    ch->address, ch->resolved);
            }
        } else {
            ch->errors.fetch_add(1, std::memory_order_relaxed);
            if (!ch->error_logged) {
                ch->error_logged = true;
                spdlog::warn("telemetry: {} ({}): {}{} (errors are counted, this is logged once)", ch->address,
                             ch->resolved, std::strerror(err), sandbox_hint(err));
            }
        }
    }
    return delivered;
}

std::uint64_t UdpSender::sent() const {
    std::uint64_t n = 0;
    for (const auto& ch : channels_) n += ch->sent.load(std::memory_order_relaxed);
    return n;
}

std::uint64_t UdpSender::dropped() const {
    std::uint64_t n = 0;
    for (const auto& ch : channels_) n += ch->dropped.load(std::memory_order_relaxed);
    return n;
}

std::uint64_t UdpSender::errors() const {
    std::uint64_t n = 0;
    for (const auto& ch : channels_) n += ch->errors.load(std::memory_order_relaxed);
    return n;
}

std::vector<DestinationStats> UdpSender::stats() const {
    std::vector<DestinationStats> out;
    for (const auto& ch : channels_) {
        DestinationStats d;
        d.address = ch->address;
        d.resolved = ch->resolved;
        d.sent = ch->sent.load(std::memory_order_relaxed);
        d.dropped = ch->dropped.load(std::memory_order_relaxed);
        d.errors = ch->errors.load(std::memory_order_relaxed);
        d.last_errno = ch->last_errno.load(std::memory_order_relaxed);
        out.push_back(std::move(d));
    }
    return out;
}

}  // namespace teleaid::telemetry
