// Tiny command-line option reading shared by the subcommands: "--name value" pairs and flags.
// The same name means the same thing in every subcommand: --out FILE names a file, --out-dir DIR
// a directory; --every N is a PNG cadence (frames between pictures); counts are whole numbers.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "teleaid/result.hpp"

namespace teleaid::app {

class Options {
public:
    Options(int argc, char** argv) {
        for (int i = 0; i < argc; ++i) args_.emplace_back(argv[i]);
    }
    // --help or -h given: `help` printed on stdout, for the command to exit 0.
    bool printed_help(const char* help) {
        if (!flag("--help") && !flag("-h")) return false;
        std::fputs(help, stdout);
        return true;
    }
    bool flag(const std::string& name) {
        for (std::size_t i = 0; i < args_.size(); ++i)
            if (args_[i] == name) {
                used_.push_back(i);
                return true;
            }
        return false;
    }
    // The value after `name`, or `fallback` when absent.
    std::string value(const std::string& name, const std::string& fallback = "") {
        for (std::size_t i = 0; i + 1 < args_.size(); ++i)
            if (args_[i] == name) {
                used_.push_back(i);
                used_.push_back(i + 1);
                return args_[i + 1];
            }
        return fallback;
    }
    // Every value after `name`, for an option that may be given several times.
    std::vector<std::string> values(const std::string& name) {
        std::vector<std::string> out;
        for (std::size_t i = 0; i + 1 < args_.size(); ++i)
            if (args_[i] == name) {
                used_.push_back(i);
                used_.push_back(i + 1);
                out.push_back(args_[i + 1]);
                ++i;
            }
        return out;
    }
    Result<double> number(const std::string& name, double fallback) {
        const std::string v = value(name);
        if (v.empty()) return fallback;
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0') return make_error(name + ": not a number: '" + v + "'");
        return x;
    }
    // A whole number (a count): "2.7" is an error, not 2.
    Result<long long> integer(const std::string& name, long long fallback) {
        const std::string v = value(name);
        if (v.empty()) return fallback;
        return whole_number(name, v);
    }
    static Result<long long> whole_number(const std::string& name, const std::string& text) {
        char* end = nullptr;
        errno = 0;
        const long long x = std::strtoll(text.c_str(), &end, 10);
        if (end == text.c_str() || *end != '\0' || errno == ERANGE)
            return make_error(name + ": not a whole number: '" + text + "'");
        return x;
    }
    // The directory of --out-dir DIR. `old_name` (the spelling this subcommand once had, e.g.
    // --out) still works, with a note on stderr saying what to write instead.
    std::string out_dir(const char* command, const std::string& fallback = "", const std::string& old_name = "--out") {
        if (std::string dir = value("--out-dir"); !dir.empty()) return dir;
        return renamed(command, old_name, "--out-dir", fallback);
    }
    // The value of `name`, or of its former spelling `old_name` with a note on stderr.
    std::string renamed(const char* command, const std::string& old_name, const std::string& name,
                        const std::string& fallback = "") {
        if (std::string v = value(name); !v.empty()) return v;
        const std::string v = value(old_name);
        if (v.empty()) return fallback;
        const char* why = name == "--out-dir" ? "--out names a file in every command" : "renamed";
        std::fprintf(stderr, "teleaid %s: '%s %s' is now '%s %s' (%s); using %s\n", command, old_name.c_str(),
                     v.c_str(), name.c_str(), v.c_str(), why, v.c_str());
        return v;
    }
    // A whole number in [min, max]: "2.5", "1e12" are not whole numbers, -1 is out of range.
    Result<long long> integer(const std::string& name, long long fallback, long long min, long long max) {
        const std::string v = value(name);
        if (v.empty()) return fallback;
        auto x = whole_number(name, v);
        if (!x) return x.error();
        if (*x < min || *x > max)
            return make_error(name + ": expected a whole number from " + std::to_string(min) + " to " +
                              std::to_string(max) + ", got '" + v + "'");
        return x;
    }
    // Comma-separated numbers.
    Result<std::vector<double>> numbers(const std::string& name) {
        std::vector<double> out;
        const std::string v = value(name);
        std::size_t pos = 0;
        while (pos < v.size()) {
            const std::size_t comma = v.find(',', pos);
            const std::string part = v.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
            char* end = nullptr;
            const double x = std::strtod(part.c_str(), &end);
            if (part.empty() || *end != '\0') return make_error(name + ": not a list of numbers: '" + v + "'");
            out.push_back(x);
            if (comma == std::string::npos) break;
            pos = comma + 1;
        }
        return out;
    }
    // Arguments not consumed by flag()/value(): positional ones, or unknown options.
    std::vector<std::string> rest() const {
        std::vector<std::string> out;
        for (std::size_t i = 0; i < args_.size(); ++i) {
            bool used = false;
            for (std::size_t u : used_) used = used || u == i;
            if (!used) out.push_back(args_[i]);
        }
        return out;
    }

private:
    std::vector<std::string> args_;
    std::vector<std::size_t> used_;
};

}  // namespace teleaid::app
