#include <cstdio>

#include "commands.hpp"

namespace teleaid::app {
int cmd_screenshots(int, char**) { std::fputs("screenshots: not built yet\n", stderr); return 2; }
}  // namespace teleaid::app
