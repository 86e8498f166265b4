#include "support/prometheus_text.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <regex>
#include <set>
#include <sstream>

namespace teleaid::test {
namespace {

const std::regex kSample(R"(^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{([a-zA-Z_][a-zA-Z0-9_]*="[^"\\]*"(,[a-zA-Z_][a-zA-Z0-9_]*="[^"\\]*")*)\})? (\S+)$)");
const std::regex kMeta(R"(^# (HELP|TYPE) ([a-zA-Z_:][a-zA-Z0-9_:]*) (.+)$)");

bool parse_number(const std::string& s, double& out) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    const std::map<std::string, double> named = {
        {"NaN", std::numeric_limits<double>::quiet_NaN()}, {"+Inf", kInf}, {"-Inf", -kInf}};
    if (auto it = named.find(s); it != named.end()) {
        out = it->second;
        return true;
    }
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return end && *end == '\0' && end != s.c_str();
}

// The family a sample belongs to: a histogram's name without its suffix.
std::string family_of(const std::string& name, const std::map<std::string, std::string>& types) {
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
        const std::string sfx(suffix);
        if (name.size() > sfx.size() && name.compare(name.size() - sfx.size(), sfx.size(), sfx) == 0) {
            const std::string base = name.substr(0, name.size() - sfx.size());
            if (auto it = types.find(base); it != types.end() && it->second == "histogram") return base;
        }
    }
    return name;
}

}  // namespace

double PrometheusText::at(const std::string& key) const {
    auto it = samples.find(key);
    return it == samples.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

PrometheusText parse_prometheus_text(const std::string& text) {
    PrometheusText out;
    std::set<std::string> helped, sampled;
    std::istringstream in(text);
    std::string line;
    int n = 0;
    const auto fail = [&](const std::string& why) {
        if (out.error.empty()) out.error = "line " + std::to_string(n) + ": " + why + ": '" + line + "'";
    };
    if (!text.empty() && text.back() != '\n') {
        out.error = "the text does not end with a newline";
        return out;
    }
    while (std::getline(in, line)) {
        ++n;
        std::smatch m;
        if (line.rfind("#", 0) == 0) {
            if (!std::regex_match(line, m, kMeta)) {
                fail("not a HELP or TYPE line");
                continue;
            }
            const std::string family = m[2];
            if (sampled.count(family)) fail("HELP/TYPE after the family's samples");
            if (m[1] == "HELP") {
                if (!helped.insert(family).second) fail("a second HELP");
            } else {
                static const std::set<std::string> kTypes = {"counter", "gauge", "histogram", "summary", "untyped"};
                if (!kTypes.count(m[3])) fail("unknown type");
                if (!out.types.emplace(family, m[3]).second) fail("a second TYPE");
            }
            continue;
        }
        if (!std::regex_match(line, m, kSample)) {
            fail("not a sample line");
            continue;
        }
        const std::string name = m[1];
        const std::string key = name + (m[2].matched ? std::string(m[2]) : std::string());
        double v = 0.0;
        if (!parse_number(m[5], v)) fail("not a number");
        const std::string family = family_of(name, out.types);
        if (!out.types.count(family)) fail("a sample without a TYPE");
        if (out.types.count(family) && out.types.at(family) == "counter" && (std::isnan(v) || v < 0))
            fail("a counter below 0");
        sampled.insert(family);
        if (!out.samples.emplace(key, v).second) fail("the same sample twice");
    }
    return out;
}

}  // namespace teleaid::test
