// [telemetry]: where the per-frame pose and error datagrams go (README "Telemetry").
#pragma once

#include <string>
#include <vector>

namespace teleaid {

struct TelemetryDestination {
    std::string address;  // "host:port", "[v6-address]:port"; the host a name or a numeric address
    std::string origin;   // where it was given, for messages: "FILE:LINE: key 'telemetry.destinations'", "--telemetry"
};

struct TelemetryParams {
    bool enabled = false;                            // off by default: no socket is opened
    std::vector<TelemetryDestination> destinations;  // one datagram per frame to each
    int multicast_ttl = 1;                           // IP TTL / IPv6 hop limit of multicast datagrams (1: this link)
};

}  // namespace teleaid
