#include "input_thread.hpp"

#include <chrono>
#include <vector>

#include <spdlog/spdlog.h>

namespace teleaid::app {

InputThread::InputThread(std::unique_ptr<CommandSource> source, Pipeline& pipeline)
    : source_(std::move(source)), pipeline_(pipeline) {
    if (!source_) return;
    if (Result<void> r = source_->start(); !r.ok()) spdlog::warn("buttons: {}", r.message());
    thread_ = std::thread([this] { loop(); });
}

InputThread::~InputThread() {
    if (!source_) return;
    stop_.store(true);
    source_->wake();
    thread_.join();
    source_->stop();
}

void InputThread::loop() {
    std::vector<CommandEvent> events;
    events.reserve(64);
    bool reported = false;
    while (!stop_.load()) {
        events.clear();
        const Result<WaitStatus> w = source_->wait(500, events);
        for (const CommandEvent& e : events) {
            spdlog::debug("buttons: {}", to_string(e.command));
            // Nothing the operator asked for is dropped: a full queue is waited out (the
            // vision thread empties it every frame).
            while (!pipeline_.post_command(e) && !stop_.load())
                std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        if (!w.ok()) {
            if (!reported) spdlog::error("buttons: {}", w.message());
            reported = true;
            std::this_thread::sleep_for(std::chrono::milliseconds(200));
            continue;
        }
        reported = false;
        if (*w == WaitStatus::kEnd) return;
    }
}

}  // namespace teleaid::app
