// A strict reader of Prometheus' text exposition format (0.0.4), as node-exporter's textfile
// collector reads it: for the tests of the metrics file.
#pragma once

#include <map>
#include <string>

namespace teleaid::test {

struct PrometheusText {
    std::map<std::string, double> samples;     // "name" or "name{labels}" → value
    std::map<std::string, std::string> types;  // family → counter, gauge, histogram, …
    std::string error;                         // "" when the whole text parsed; else "line N: why"
    double at(const std::string& key) const;   // NaN when absent
};

// Every line is "# HELP family text", "# TYPE family type" (before the family's first sample,
// once) or "name[{label="value",…}] number"; a sample's family has a TYPE; a histogram's samples
// are its _bucket, _sum and _count; names and labels match Prometheus' grammar; no key twice.
PrometheusText parse_prometheus_text(const std::string& text);

}  // namespace teleaid::test
