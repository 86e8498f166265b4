#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_render(int, char**) { std::fputs("render: not yet\n", stderr); return 2; }
}
