// Minimal JSON text building for the CLI's JSON Lines output (no parsing).
#pragma once

#include <array>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "teleaid/geometry/transform.hpp"

namespace teleaid::json {

std::string quote(std::string_view s);          // a JSON string literal, escaped
std::string number(double v, int digits = 10);  // null for NaN/inf
std::string matrix4(const Transform& T);        // 4×4 row-major nested array
template <std::size_t N>
std::string points(const std::array<Eigen::Vector2d, N>& pts, int digits = 10) {
    std::string s = "[";
    for (std::size_t i = 0; i < N; ++i) {
        if (i) s += ", ";
        s += "[" + number(pts[i].x(), digits) + ", " + number(pts[i].y(), digits) + "]";
    }
    return s + "]";
}

// Appends `"key": value` pairs into one object: o.add("a", number(1)); o.str() → {"a": 1}.
class Object {
public:
    Object& add(std::string_view key, const std::string& raw_value);
    Object& add_string(std::string_view key, std::string_view value) { return add(key, quote(value)); }
    Object& add_bool(std::string_view key, bool v) { return add(key, v ? "true" : "false"); }
    std::string str() const { return body_.empty() ? "{}" : "{" + body_ + "}"; }

private:
    std::string body_;
};

}  // namespace teleaid::json
