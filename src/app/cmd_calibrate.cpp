#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_calibrate(int, char**) { std::fputs("calibrate: not built yet\n", stderr); return 2; }
}  // namespace teleaid::app
