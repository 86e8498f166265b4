// The button panel on its own thread (docs/DESIGN.md "Threads"): presses become commands in the
// pipeline's ring. `teleaid run` and `teleaid replay --panel` use it.
#pragma once

#include <atomic>
#include <memory>
#include <thread>

#include "teleaid/input/command_source.hpp"
#include "teleaid/pipeline/pipeline.hpp"

namespace teleaid::app {

// Starts the source and its thread; a null source: no panel, nothing runs.
class InputThread {
public:
    InputThread(std::unique_ptr<CommandSource> source, Pipeline& pipeline);
    ~InputThread();
    InputThread(const InputThread&) = delete;
    InputThread& operator=(const InputThread&) = delete;

private:
    void loop();
    std::unique_ptr<CommandSource> source_;
    Pipeline& pipeline_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

}  // namespace teleaid::app
