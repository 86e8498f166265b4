// A small, strict JSON parser for tests that read teleaid's JSON back (datagrams, log lines):
// the whole grammar of RFC 8259, numbers as doubles (and their text, to compare digits).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace teleaid::test {

struct JsonValue {
    enum class Kind { null, boolean, number, string, array, object };
    Kind kind = Kind::null;
    bool boolean = false;
    double number = 0.0;
    std::string text;  // the string's value, or the number as written
    std::vector<JsonValue> array;
    std::vector<std::pair<std::string, JsonValue>> members;  // in order

    bool has(std::string_view key) const { return find(key) != nullptr; }
    const JsonValue* find(std::string_view key) const;
    // The member `key`; a null value when absent.
    const JsonValue& operator[](std::string_view key) const;
};

// The value, or nullopt with `error` saying where the text is not JSON. Trailing text other
// than white space is an error.
std::optional<JsonValue> parse_json(std::string_view text, std::string* error = nullptr);

}  // namespace teleaid::test
