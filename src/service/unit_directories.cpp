#include "teleaid/service/unit_directories.hpp"

#include <cstdlib>

namespace teleaid {

std::string unit_directory(const char* variable) {
    const char* value = std::getenv(variable);
    if (!value) return {};
    std::string first(value);
    first = first.substr(0, first.find(':'));
    while (first.size() > 1 && first.back() == '/') first.pop_back();
    return first;
}

std::string snapshot_file(const ServiceParams& params) {
    if (!params.snapshot_file.empty()) return params.snapshot_file;
    for (const char* variable : {"STATE_DIRECTORY", "RUNTIME_DIRECTORY"})
        if (std::string dir = unit_directory(variable); !dir.empty()) return dir + "/snapshot.png";
    return "/tmp/teleaid-snapshot.png";
}

}  // namespace teleaid
