#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_check_config(int, char**) { std::fputs("check_config: not built yet\n", stderr); return 2; }
}  // namespace teleaid::app
