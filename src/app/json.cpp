#include "json.hpp"

#include <cmath>
#include <cstdio>

namespace teleaid::json {

std::string quote(std::string_view s) {
    std::string out = "\"";
    for (char c : s) {
        switch (c) {
            case '"': out += "\\\""; break;
            case '\\': out += "\\\\"; break;
            case '\n': out += "\\n"; break;
            case '\t': out += "\\t"; break;
            case '\r': out += "\\r"; break;
            default:
                if (static_cast<unsigned char>(c) < 0x20) {
                    char buf[8];
                    std::snprintf(buf, sizeof buf, "\\u%04x", c);
                    out += buf;
                } else {
                    out += c;
                }
        }
    }
    return out + "\"";
}

std::string number(double v, int digits) {
    if (!std::isfinite(v)) return "null";
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    return buf;
}

std::string matrix4(const Transform& T) {
    const Eigen::Matrix4d& M = T.matrix();
    std::string s = "[";
    for (int r = 0; r < 4; ++r) {
        if (r) s += ", ";
        s += "[";
        for (int c = 0; c < 4; ++c) {
            if (c) s += ", ";
            s += number(M(r, c), 14);
        }
        s += "]";
    }
    return s + "]";
}

Object& Object::add(std::string_view key, const std::string& raw_value) {
    if (!body_.empty()) body_ += ", ";
    body_ += quote(key) + ": " + raw_value;
    return *this;
}

}  // namespace teleaid::json
