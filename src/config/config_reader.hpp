// The config reader shared by every section parser (private to src/config). A Reader collects
// every error, "FILE:LINE: key 'section.key': what is wrong", so that check-config lists them
// all; a key that fails keeps its default, and a section's checks across keys (max >= min …) run
// only where the section's keys read cleanly (failed()). A section parser stays a straight list
// of keys.
#pragma once

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "teleaid/config/config.hpp"
#include "teleaid/result.hpp"

namespace teleaid::config_detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::string format_number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

inline std::string_view type_name(toml::node_type t) {
    switch (t) {
        case toml::node_type::table: return "table";
        case toml::node_type::array: return "array";
        case toml::node_type::string: return "string";
        case toml::node_type::integer: return "integer";
        case toml::node_type::floating_point: return "floating-point number";
        case toml::node_type::boolean: return "boolean";
        case toml::node_type::date: return "date";
        case toml::node_type::time: return "time";
        case toml::node_type::date_time: return "date-time";
        case toml::node_type::none: break;
    }
    return "nothing";
}

// A closed or half-open interval a value must lie in, with its own wording for messages.
struct Range {
    double lo = -kInf;
    double hi = kInf;
    bool lo_open = false;  // lo itself excluded

    bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && v <= hi; }
    std::string describe() const {
        if (hi == kInf) return std::string(lo_open ? "> " : ">= ") + format_number(lo);
        return std::string(lo_open ? "in (" : "in [") + format_number(lo) + ", " + format_number(hi) + "]";
    }
};
inline constexpr Range kPositive{0.0, kInf, true};
inline constexpr Range kNonNegative{0.0, kInf, false};
inline constexpr Range kAny{};

// One [section] of the file; `table` is null when the section is absent, and then every
// getter leaves its default alone.
struct Section {
    std::string name;
    const toml::table* table = nullptr;
    int line = 0;

    const toml::node* get(std::string_view key) const { return table ? table->get(key) : nullptr; }
};

// Reads values into a Config, collecting every error (one line each, in file order of the
// sections as read).
class Reader {
public:
    // More than this many problems in one file are not listed one by one.
    static constexpr std::size_t kMaxErrors = 100;

    explicit Reader(std::string file) : file_(std::move(file)) {}

    // The section read from now on: failed() speaks of it alone.
    void begin_section() { section_errors_ = 0; }
    // An error in the current section (its checks across keys are then skipped).
    bool failed() const { return section_errors_ > 0; }
    // An error anywhere in the file.
    bool any_failed() const { return !errors_.empty(); }
    std::size_t error_count() const { return errors_.size(); }
    const std::string& file() const { return file_; }
    // Every problem, one "FILE:LINE: ..." line each, in line order.
    Error error() const {
        std::vector<std::pair<int, std::string>> sorted = errors_;
        std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        std::string text;
        for (const auto& e : sorted) text += (text.empty() ? "" : "\n") + e.second;
        if (dropped_ > 0) text += "\n" + file_ + ": " + std::to_string(dropped_) + " more problems not listed";
        return make_error(std::move(text));
    }

    void fail(int line, std::string what) {
        ++section_errors_;
        if (errors_.size() >= kMaxErrors) {
            ++dropped_;
            return;
        }
        errors_.emplace_back(line, file_ + ":" + std::to_string(line) + ": " + std::move(what));
    }
    void fail_key(int line, const Section& s, std::string_view key, std::string what) {
        fail(line, "key '" + s.name + "." + std::string(key) + "': " + std::move(what));
    }
    // Accepted, but worth a line in the log (a deprecated key).
    void warn_key(int line, const Section& s, std::string_view key, std::string what) {
        warnings_.push_back(file_ + ":" + std::to_string(line) + ": key '" + s.name + "." + std::string(key) +
                            "': " + std::move(what));
    }
    std::vector<std::string> take_warnings() { return std::move(warnings_); }

    static int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }
    int line_of(const Section& s, std::string_view key) const {
        const toml::node* n = s.get(key);
        return n ? line_of(*n) : s.line;
    }

    // Unknown keys are refused: a misspelt key must not silently keep its default.
    void only_keys(const Section& s, std::initializer_list<std::string_view> known) {
        if (!s.table) return;
        for (auto&& [key, node] : *s.table) {
            bool ok = false;
            for (const auto k : known) ok = ok || key.str() == k;
            if (!ok) {
                const int line = key.source().begin.line ? static_cast<int>(key.source().begin.line) : line_of(node);
                fail(line, "unknown key '" + s.name + "." + std::string(key.str()) + "'");
            }
        }
    }

    // A number (integer or float) from a node; false (and an error) otherwise.
    bool to_number(const toml::node& n, const Section& s, std::string_view key, double& out) {
        if (const auto* i = n.as_integer()) {
            out = static_cast<double>(i->get());
        } else if (const auto* f = n.as_floating_point()) {
            out = f->get();
        } else {
            fail_key(line_of(n), s, key, "expected a number, got " + std::string(type_name(n.type())));
            return false;
        }
        if (!std::isfinite(out)) {
            fail_key(line_of(n), s, key, "must be a finite number");
            return false;
        }
        return true;
    }

    void number(const Section& s, std::string_view key, double& out, Range range) {
        const toml::node* n = s.get(key);
        if (!n) return;
        double v = 0.0;
        if (!to_number(*n, s, key, v)) return;
        if (!range.contains(v)) {
            fail_key(line_of(*n), s, key, "must be " + range.describe() + ", got " + format_number(v));
            return;
        }
        out = v;
    }

    void integer(const Section& s, std::string_view key, int& out, long long lo, long long hi) {
        const toml::node* n = s.get(key);
        if (!n) return;
        const auto* i = n->as_integer();
        if (!i) {
            fail_key(line_of(*n), s, key, "expected an integer, got " + std::string(type_name(n->type())));
            return;
        }
        const long long v = i->get();
        if (v < lo || v > hi) {
            fail_key(line_of(*n), s, key,
                     "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + std::to_string(v));
            return;
        }
        out = static_cast<int>(v);
    }

    // An array of exactly `count` numbers, each in `range`.
    void numbers(const Section& s, std::string_view key, double* out, std::size_t count, Range range) {
        const toml::node* n = s.get(key);
        if (!n) return;
        read_numbers(*n, s, key, out, count, range, "");
    }

    void string(const Section& s, std::string_view key, std::string& out) {
        const toml::node* n = s.get(key);
        if (!n) return;
        const auto* str = n->as_string();
        if (!str) {
            fail_key(line_of(*n), s, key, "expected a string, got " + std::string(type_name(n->type())));
            return;
        }
        out = str->get();
    }

    bool read_numbers(const toml::node& n, const Section& s, std::string_view key, double* out, std::size_t count,
                      Range range, const std::string& context) {
        const auto* arr = n.as_array();
        if (!arr) {
            fail_key(line_of(n), s, key,
                     context + "expected an array of " + std::to_string(count) + " numbers, got " +
                         std::string(type_name(n.type())));
            return false;
        }
        if (arr->size() != count) {
            fail_key(
                line_of(n), s, key,
                context + "expected exactly " + std::to_string(count) + " numbers, got " + std::to_string(arr->size()));
            return false;
        }
        double tmp[8] = {};
        assert(count <= 8);
        for (std::size_t i = 0; i < count; ++i) {
            const std::string elem = context + "element " + std::to_string(i + 1) + ": ";
            const toml::node& e = (*arr)[i];
            if (!e.is_number()) {
                fail_key(line_of(e), s, key, elem + "expected a number, got " + std::string(type_name(e.type())));
                return false;
            }
            double v = 0.0;
            if (!to_number(e, s, key, v)) return false;
            if (!range.contains(v)) {
                fail_key(line_of(e), s, key, elem + "must be " + range.describe() + ", got " + format_number(v));
                return false;
            }
            tmp[i] = v;
        }
        for (std::size_t i = 0; i < count; ++i) out[i] = tmp[i];
        return true;
    }

    void boolean(const Section& s, std::string_view key, bool& out) {
        const toml::node* n = s.get(key);
        if (!n) return;
        const auto* b = n->as_boolean();
        if (!b) {
            fail_key(line_of(*n), s, key, "expected true or false, got " + std::string(type_name(n->type())));
            return;
        }
        out = b->get();
    }

    // A string that must be one of `choices`; its index goes to `out`.
    void choice(const Section& s, std::string_view key, int& out, std::initializer_list<std::string_view> choices) {
        const toml::node* n = s.get(key);
        if (!n) return;
        std::string v;
        const std::size_t before = error_count();
        string(s, key, v);
        if (error_count() != before) return;
        int i = 0;
        std::string list;
        for (const auto c : choices) {
            if (v == c) {
                out = i;
                return;
            }
            list += (i ? ", \"" : "\"") + std::string(c) + "\"";
            ++i;
        }
        fail_key(line_of(*n), s, key, "must be one of " + list + ", got \"" + v + "\"");
    }

private:
    std::string file_;
    std::vector<std::pair<int, std::string>> errors_;  // line, message
    std::size_t dropped_ = 0;
    int section_errors_ = 0;
    std::vector<std::string> warnings_;
};

}  // namespace teleaid::config_detail
