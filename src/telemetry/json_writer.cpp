#include "teleaid/telemetry/json_writer.hpp"

#include <charconv>
#include <cmath>
#include <cstring>

namespace teleaid::telemetry {

std::size_t format_number(double v, std::span<char, kMaxNumberChars> out) {
    if (!std::isfinite(v)) {
        std::memcpy(out.data(), "null", 4);
        return 4;
    }
    const auto [end, ec] = std::to_chars(out.data(), out.data() + out.size(), v);
    // Cannot fail: the buffer holds the longest shortest-form double.
    return ec == std::errc() ? static_cast<std::size_t>(end - out.data()) : 0;
}

void JsonWriter::put(std::string_view s) {
    if (overflow_ || s.size() > out_.size() - size_) {
        overflow_ = true;
        return;
    }
    std::memcpy(out_.data() + size_, s.data(), s.size());
    size_ += s.size();
}

void JsonWriter::put(char c) { put(std::string_view(&c, 1)); }

void JsonWriter::separator() {
    if (after_key_) {
        after_key_ = false;
        return;
    }
    if (!first_[depth_]) put(", ");
    first_[depth_] = false;
}

JsonWriter& JsonWriter::begin_object() {
    separator();
    put('{');
    if (depth_ < kMaxDepth)
        first_[++depth_] = true;
    else
        overflow_ = true;
    return *this;
}

JsonWriter& JsonWriter::end_object() {
    put('}');
    if (depth_ > 0) --depth_;
    return *this;
}

JsonWriter& JsonWriter::begin_array() {
    separator();
    put('[');
    if (depth_ < kMaxDepth)
        first_[++depth_] = true;
    else
        overflow_ = true;
    return *this;
}

JsonWriter& JsonWriter::end_array() {
    put(']');
    if (depth_ > 0) --depth_;
    return *this;
}

JsonWriter& JsonWriter::key(std::string_view k) {
    string(k);
    put(": ");
    after_key_ = true;
    return *this;
}

JsonWriter& JsonWriter::number(double v) {
    separator();
    char buf[kMaxNumberChars];
    put(std::string_view(buf, format_number(v, buf)));
    return *this;
}

JsonWriter& JsonWriter::integer(std::int64_t v) {
    separator();
    char buf[24];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    put(std::string_view(buf, static_cast<std::size_t>(end - buf)));
    return *this;
}

JsonWriter& JsonWriter::unsigned_integer(std::uint64_t v) {
    separator();
    char buf[24];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    put(std::string_view(buf, static_cast<std::size_t>(end - buf)));
    return *this;
}

JsonWriter& JsonWriter::boolean(bool v) {
    separator();
    put(v ? "true" : "false");
    return *this;
}

JsonWriter& JsonWriter::raw_value(std::string_view json) {
    separator();
    put(json);
    return *this;
}

namespace {

// Length of the valid UTF-8 sequence starting at s[i] (1..4), or 0 if it is not one.
std::size_t utf8_sequence(std::string_view s, std::size_t i) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
    const unsigned char c = b(i);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) return 1;
    if ((c & 0xE0) == 0xC0)
        n = 2, cp = c & 0x1Fu;
    else if ((c & 0xF0) == 0xE0)
        n = 3, cp = c & 0x0Fu;
    else if ((c & 0xF8) == 0xF0)
        n = 4, cp = c & 0x07u;
    else
        return 0;
    if (i + n > s.size()) return 0;
    for (std::size_t k = 1; k < n; ++k) {
        if ((b(i + k) & 0xC0) != 0x80) return 0;
        cp = (cp << 6) | (b(i + k) & 0x3Fu);
    }
    // Overlong forms, surrogates and values past U+10FFFF are not UTF-8.
    static constexpr std::uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMin[n] || (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF) return 0;
    return n;
}

}  // namespace

JsonWriter& JsonWriter::string(std::string_view s) {
    separator();
    put('"');
    for (std::size_t i = 0; i < s.size();) {
        const char c = s[i];
        const auto u = static_cast<unsigned char>(c);
        if (c == '"' || c == '\\') {
            put('\\');
            put(c);
            ++i;
        } else if (u < 0x20) {
            static constexpr char kHex[] = "0123456789abcdef";
            const char esc[6] = {'\\', 'u', '0', '0', kHex[u >> 4], kHex[u & 15]};
            put(std::string_view(esc, 6));
            ++i;
        } else if (const std::size_t n = utf8_sequence(s, i)) {
            put(s.substr(i, n));
            i += n;
        } else {
            put("\\ufffd");
            ++i;
        }
    }
    put('"');
    return *this;
}

}  // namespace teleaid::telemetry
