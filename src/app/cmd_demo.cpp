#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_demo(int, char**) { std::fputs("demo: not yet\n", stderr); return 2; }
}
