// JSON text into a caller's fixed buffer: no allocation, so the per-frame paths (the telemetry
// datagram, the per-frame log) can use it. Numbers are written in the shortest form that reads
// back as the same double (std::to_chars), so a value in a datagram and in the log line of the
// same frame are the same number, digit for digit. Separators are ", " and ": ".
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace teleaid::telemetry {

// Longest text format_number() writes ("-2.2250738585072014e-308").
inline constexpr std::size_t kMaxNumberChars = 24;

// `v` as a JSON number, shortest round-trip form; "null" for NaN and infinities. Returns the
// characters written into `out` (at least kMaxNumberChars long), no NUL.
std::size_t format_number(double v, std::span<char, kMaxNumberChars> out);

class JsonWriter {
public:
    explicit JsonWriter(std::span<char> out) : out_(out) {}

    JsonWriter& begin_object();
    JsonWriter& end_object();
    JsonWriter& begin_array();
    JsonWriter& end_array();
    // The key of the next member (the separator before it is written as needed).
    JsonWriter& key(std::string_view k);
    JsonWriter& number(double v);
    JsonWriter& integer(std::int64_t v);
    JsonWriter& unsigned_integer(std::uint64_t v);
    JsonWriter& boolean(bool v);
    // A JSON string: '"', '\\' and control characters escaped; bytes that are not valid UTF-8
    // become U+FFFD, so the text stays valid UTF-8 whatever the input.
    JsonWriter& string(std::string_view s);
    // Already-formatted JSON text, written as one value.
    JsonWriter& raw_value(std::string_view json);

    // False once anything did not fit: the text is then incomplete and must not be used.
    bool ok() const { return !overflow_; }
    std::size_t size() const { return size_; }
    std::string_view text() const { return {out_.data(), size_}; }

private:
    void separator();  // ", " between values of an array or members of an object
    void put(std::string_view s);
    void put(char c);

    static constexpr int kMaxDepth = 16;
    std::span<char> out_;
    std::size_t size_ = 0;
    bool overflow_ = false;
    int depth_ = 0;
    bool first_[kMaxDepth + 1] = {true};  // nothing written yet at this depth
    bool after_key_ = false;
};

}  // namespace teleaid::telemetry
