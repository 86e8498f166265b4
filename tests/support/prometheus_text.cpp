#include "support/prometheus_text.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>
#include <sstream>

namespace teleaid::test {
namespace {

bool name_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_' || c == ':'; }
bool name_char(char c) { return name_start(c) || std::isdigit(static_cast<unsigned char>(c)); }

// A metric name at `i` (moved past it); "" when there is none.
std::string read_name(const std::string& s, std::size_t& i, bool colons = true) {
    const std::size_t start = i;
    if (i >= s.size() || !name_start(s[i]) || (!colons && s[i] == ':')) return {};
    ++i;
    while (i < s.size() && name_char(s[i]) && (colons || s[i] != ':')) ++i;
    return s.substr(start, i - start);
}

// "name[{label="value",...}] value": the name, the "{...}" part as written, the value text.
bool split_sample(const std::string& s, std::string& name, std::string& labels, std::string& value) {
    std::size_t i = 0;
    name = read_name(s, i);
    if (name.empty()) return false;
    const std::size_t labels_start = i;
    if (i < s.size() && s[i] == '{') {
        ++i;
        for (;;) {
            if (read_name(s, i, false).empty() || i + 1 >= s.size() || s[i] != '=' || s[i + 1] != '"') return false;
            i += 2;
            while (i < s.size() && s[i] != '"' && s[i] != '\\' && s[i] != '\n') ++i;
            if (i >= s.size() || s[i] != '"') return false;
            ++i;
            if (i < s.size() && s[i] == ',') {
                ++i;
                continue;
            }
            if (i < s.size() && s[i] == '}') break;
            return false;
        }
        ++i;
    }
    labels = s.substr(labels_start, i - labels_start);
    if (i >= s.size() || s[i] != ' ') return false;
    value = s.substr(i + 1);
    return !value.empty() && value.find(' ') == std::string::npos;
}

// "# HELP family text" or "# TYPE family type".
bool split_meta(const std::string& s, std::string& what, std::string& family, std::string& rest) {
    if (s.rfind("# HELP ", 0) != 0 && s.rfind("# TYPE ", 0) != 0) return false;
    what = s.substr(2, 4);
    std::size_t i = 7;
    family = read_name(s, i);
    if (family.empty() || i >= s.size() || s[i] != ' ') return false;
    rest = s.substr(i + 1);
    return !rest.empty();
}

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
        if (line.rfind("#", 0) == 0) {
            std::string what, family, rest;
            if (!split_meta(line, what, family, rest)) {
                fail("not a HELP or TYPE line");
                continue;
            }
            if (sampled.count(family)) fail("HELP/TYPE after the family's samples");
            if (what == "HELP") {
                if (!helped.insert(family).second) fail("a second HELP");
            } else {
                static const std::set<std::string> kTypes = {"counter", "gauge", "histogram", "summary", "untyped"};
                if (!kTypes.count(rest)) fail("unknown type");
                if (!out.types.emplace(family, rest).second) fail("a second TYPE");
            }
            continue;
        }
        std::string name, labels, value;
        if (!split_sample(line, name, labels, value)) {
            fail("not a sample line");
            continue;
        }
        const std::string key = name + labels;
        double v = 0.0;
        if (!parse_number(value, v)) fail("not a number");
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
