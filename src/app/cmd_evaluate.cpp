#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_evaluate(int, char**) { std::fputs("evaluate: not yet\n", stderr); return 2; }
}
