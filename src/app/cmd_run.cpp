#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_run(int, char**) { std::fputs("run: not built yet\n", stderr); return 2; }
}  // namespace teleaid::app
