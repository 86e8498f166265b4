#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_replay(int, char**) { std::fputs("replay: not built yet\n", stderr); return 2; }
}  // namespace teleaid::app
