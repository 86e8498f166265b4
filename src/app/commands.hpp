// The CLI subcommands. Each takes the arguments after its name and returns the exit status;
// each catches its own errors and reports them on stderr (main is the last resort).
#pragma once

#include <string>

namespace teleaid {
struct Detection;
struct RenderTruth;
struct SceneParams;
}  // namespace teleaid

namespace teleaid::app {

// The JSON object `teleaid detect` prints for one image (docs/DESIGN.md "teleaid detect"), without a newline.
std::string detection_json(const std::string& image, const Detection& detection);
// The ground-truth JSON object of a rendered frame (the eval-sample truth.jsonl fields).
std::string truth_json(const std::string& image, const RenderTruth& truth, const SceneParams& scene);

int cmd_detect(int argc, char** argv);
int cmd_render(int argc, char** argv);
int cmd_evaluate(int argc, char** argv);
int cmd_demo(int argc, char** argv);
int cmd_replay(int argc, char** argv);
int cmd_run(int argc, char** argv);
int cmd_bench(int argc, char** argv);
int cmd_calibrate(int argc, char** argv);
int cmd_check_config(int argc, char** argv);
int cmd_screenshots(int argc, char** argv);
int cmd_trials(int argc, char** argv);
int cmd_record(int argc, char** argv);

}  // namespace teleaid::app
