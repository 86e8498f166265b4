// "host:port" destinations as the config and the command line give them.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "teleaid/result.hpp"

namespace teleaid::telemetry {

struct Endpoint {
    std::string host;        // a name, an IPv4 address, or an IPv6 address without its brackets
    std::uint16_t port = 0;  // 1..65535
};

// "host:port", "192.0.2.7:5005", "[2001:db8::7]:5005", "[ff02::1%eth0]:5005". The error says
// what is wrong with the text (no port, port 0, an IPv6 address without brackets, ...).
Result<Endpoint> parse_endpoint(std::string_view text);

}  // namespace teleaid::telemetry
