#include "sections.hpp"

#include "teleaid/telemetry/endpoint.hpp"

namespace teleaid::config_detail {

// The addresses are checked as text here; whether their hosts resolve is for check-config and
// start-up (telemetry::resolve_destinations), not for reading a file.
void read_telemetry_section(Reader& r, const Section& s, Config& cfg) {
    TelemetryParams& p = cfg.telemetry;
    r.only_keys(s, {"enabled", "destinations", "multicast_ttl"});
    r.boolean(s, "enabled", p.enabled);
    r.integer(s, "multicast_ttl", p.multicast_ttl, 0, 255);
    if (const toml::node* n = s.get("destinations"); n && !r.failed()) {
        const auto* arr = n->as_array();
        if (!arr) {
            r.fail_key(Reader::line_of(*n), s, "destinations",
                       "expected an array of \"host:port\" strings, got " + std::string(type_name(n->type())));
            return;
        }
        std::vector<TelemetryDestination> destinations;
        for (std::size_t i = 0; i < arr->size(); ++i) {
            const toml::node& e = (*arr)[i];
            const std::string elem = "element " + std::to_string(i + 1) + ": ";
            const auto* str = e.as_string();
            if (!str) {
                r.fail_key(Reader::line_of(e), s, "destinations",
                           elem + "expected a \"host:port\" string, got " + std::string(type_name(e.type())));
                return;
            }
            if (auto endpoint = telemetry::parse_endpoint(str->get()); !endpoint) {
                r.fail_key(Reader::line_of(e), s, "destinations",
                           elem + "\"" + str->get() + "\": " + endpoint.message());
                return;
            }
            destinations.push_back(
                {str->get(), r.file() + ":" + std::to_string(Reader::line_of(e)) + ": key 'telemetry.destinations'"});
        }
        p.destinations = std::move(destinations);
    }
    if (!r.failed() && p.enabled && p.destinations.empty())
        r.fail_key(r.line_of(s, "enabled"), s, "destinations", "enabled = true needs at least one \"host:port\"");
}

}  // namespace teleaid::config_detail
