#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_bench(int, char**) { std::fputs("bench: not built yet\n", stderr); return 2; }
}  // namespace teleaid::app
