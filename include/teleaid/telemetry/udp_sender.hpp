// Outbound UDP to the telemetry destinations: one connected, non-blocking datagram socket per
// destination (connected, so that an ICMP "port unreachable" comes back as ECONNREFUSED on a
// later send and is counted). Nothing listens and nothing is received.
//
// send() never blocks: a full socket buffer drops the datagram for that destination and counts
// it; a destination that goes away (ECONNREFUSED, ENETUNREACH, EHOSTUNREACH, a firewall's EPERM)
// is counted and logged once, never fatal. Errors in the configuration (an address that does
// not parse, a host that does not resolve, a socket the sandbox refuses) are errors of open().
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "teleaid/result.hpp"
#include "teleaid/telemetry/telemetry_params.hpp"

namespace teleaid::telemetry {

// Resolves every destination of `params` without opening anything: the numeric "addr:port" of
// each, or the first error, naming where the destination was given and its text.
Result<std::vector<std::string>> resolve_destinations(const TelemetryParams& params);

struct DestinationStats {
    std::string address;   // as configured
    std::string resolved;  // numeric, "192.0.2.7:5005", "[2001:db8::7]:5005"
    std::uint64_t sent = 0;
    std::uint64_t dropped = 0;  // the socket buffer was full
    std::uint64_t errors = 0;   // the destination refused or could not be reached
    int last_errno = 0;
};

class UdpSender {
public:
    // Resolves and opens every destination of `params` (which must be enabled and name at
    // least one).
    static Result<std::unique_ptr<UdpSender>> open(const TelemetryParams& params);
    // Testing: sends into `fd`, an already connected datagram socket (e.g. one end of an
    // AF_UNIX socketpair); the sender owns and closes it.
    static std::unique_ptr<UdpSender> adopt(int fd, std::string name);

    ~UdpSender();
    UdpSender(const UdpSender&) = delete;
    UdpSender& operator=(const UdpSender&) = delete;

    // One thread only. Sends `datagram` to every destination without blocking; returns how
    // many took it. Allocates nothing (but the first drop or error of a destination, logged once).
    std::size_t send(std::span<const char> datagram) noexcept;

    // Any thread.
    std::size_t destination_count() const { return channels_.size(); }
    std::uint64_t sent() const;
    std::uint64_t dropped() const;
    std::uint64_t errors() const;
    std::vector<DestinationStats> stats() const;

private:
    struct Channel;
    UdpSender();
    std::vector<std::unique_ptr<Channel>> channels_;
};

}  // namespace teleaid::telemetry
