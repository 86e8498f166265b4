// The operator's button panel on GPIO lines (libgpiod 1.6, the v1 API): both-edge events with
// the kernel's CLOCK_MONOTONIC timestamps, waited for with poll() on the lines' event fds,
// debounced in software (debounce.hpp) into short and long presses.
//
// Failure is survived, not fatal: a missing chip, a line that is busy (EBUSY: another program
// holds it) or not found, and a chip that goes away are reported (once per distinct problem)
// and retried from wait() with a growing interval (1 s .. 30 s); the lines that work meanwhile
// keep working. An interrupted poll (EINTR) is just an early return.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "teleaid/input/button_map.hpp"
#include "teleaid/input/command_source.hpp"
#include "teleaid/input/debounce.hpp"

struct gpiod_chip;
struct gpiod_line;

namespace teleaid {

struct GpioOptions {
    std::string chip = "gpiochip0";  // name, label, number or /dev path (gpiod_chip_open_lookup)
    bool active_low = true;
    bool pull_up = true;  // falls back to no bias where the kernel or chip has none
    DebounceParams debounce;
    std::string consumer = "teleaid";  // shown by gpioinfo next to the lines held
};

class GpioButtons final : public CommandSource {
public:
    // Only bindings with a `line` are used; key-only bindings are ignored here.
    GpioButtons(GpioOptions options, ButtonMap map);
    ~GpioButtons() override;

    // Opens the chip and requests every bound line. An error lists what failed; the source
    // works with the rest and retries the failures from wait().
    Result<void> start() override;
    void stop() override;
    Result<WaitStatus> wait(int timeout_ms, std::vector<CommandEvent>& out) override;
    std::string describe() const override;

    int lines_bound() const;      // bindings with a GPIO line
    int lines_requested() const;  // of those, held and delivering events now

private:
    struct Line {
        int binding = -1;
        std::string name;              // as in the config
        gpiod_line* handle = nullptr;  // requested when non-null
        int fd = -1;
        std::string problem;  // why it is not requested ("" when it is)
    };
    Result<void> open_chip();
    Result<void> request_line(Line& l);
    void release_line(Line& l);
    void close_chip();
    // Opens what is not open; true if everything is; the error text lists what is not.
    std::string retry(std::int64_t now_ns);
    void report_retry(const std::string& problems);

    GpioOptions options_;
    ButtonMap map_;
    Debouncer debouncer_;
    gpiod_chip* chip_ = nullptr;
    std::string chip_problem_;
    std::vector<Line> lines_;
    bool started_ = false;
    bool warned_no_bias_ = false;
    std::int64_t next_retry_ns_ = 0;
    std::int64_t retry_interval_ns_ = 0;
    std::string last_reported_;
    std::vector<RawEdge> edges_;
    std::vector<Press> presses_;
};

}  // namespace teleaid
