// The CLI subcommands. Each takes the arguments after its name and returns the exit status;
// each catches its own errors and reports them on stderr (main is the last resort).
#pragma once

namespace teleaid::app {

int cmd_detect(int argc, char** argv);
int cmd_render(int argc, char** argv);
int cmd_evaluate(int argc, char** argv);
int cmd_demo(int argc, char** argv);

}  // namespace teleaid::app
