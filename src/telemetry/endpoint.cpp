#include "teleaid/telemetry/endpoint.hpp"

namespace teleaid::telemetry {

Result<Endpoint> parse_endpoint(std::string_view text) {
    constexpr std::string_view kForm = " (expected \"host:port\", or \"[IPv6 address]:port\")";
    if (text.empty()) return make_error(std::string("empty") + std::string(kForm));
    for (char c : text)
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r')
            return make_error("contains white space" + std::string(kForm));
    Endpoint e;
    std::string_view port;
    if (text.front() == '[') {
        const std::size_t close = text.find(']');
        if (close == std::string_view::npos) return make_error("no ']' after the IPv6 address" + std::string(kForm));
        e.host = std::string(text.substr(1, close - 1));
        if (e.host.empty()) return make_error("no address inside [ ]" + std::string(kForm));
        if (close + 1 >= text.size() || text[close + 1] != ':')
            return make_error("no ':port' after ']'" + std::string(kForm));
        port = text.substr(close + 2);
    } else {
        const std::size_t colon = text.rfind(':');
        if (colon == std::string_view::npos) return make_error("no port" + std::string(kForm));
        e.host = std::string(text.substr(0, colon));
        if (e.host.empty()) return make_error("no host" + std::string(kForm));
        if (e.host.find(':') != std::string::npos)
            return make_error("an IPv6 address needs brackets: \"[" + e.host +
                              "]:" + std::string(text.substr(colon + 1)) + "\"");
        port = text.substr(colon + 1);
    }
    if (port.empty()) return make_error("no port after ':'" + std::string(kForm));
    unsigned long value = 0;
    for (char c : port) {
        if (c < '0' || c > '9') return make_error("port '" + std::string(port) + "' is not a number");
        value = value * 10 + static_cast<unsigned long>(c - '0');
        if (value > 65535) return make_error("port " + std::string(port) + " is out of range (1..65535)");
    }
    if (value == 0) return make_error("port 0 is not a destination (1..65535)");
    e.port = static_cast<std::uint16_t>(value);
    return e;
}

}  // namespace teleaid::telemetry
