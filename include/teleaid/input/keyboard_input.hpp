// Commands from a terminal's keys, for the bench (keys from the bindings' `key`/`long_key`).
// On a tty the terminal goes to raw mode (no echo, no line buffering; Ctrl-C still signals)
// from start() until stop(), which restores it. A pipe works too (tests, `echo c | teleaid`).
#pragma once

#include <termios.h>

#include <string>
#include <vector>

#include "teleaid/input/button_map.hpp"
#include "teleaid/input/command_source.hpp"

namespace teleaid {

class KeyboardInput final : public CommandSource {
public:
    // `device`: a tty path to open, or "" for the standard input (not closed by stop()).
    KeyboardInput(std::string device, ButtonMap map);
    ~KeyboardInput() override;

    Result<void> start() override;
    void stop() override;
    Result<WaitStatus> wait(int timeout_ms, std::vector<CommandEvent>& out) override;
    std::string describe() const override;

    // Key codes in a chunk of terminal input (escape sequences for the arrows); exposed for tests.
    static void decode_keys(const unsigned char* bytes, std::size_t n, std::vector<int>& keys);
    bool raw_mode() const { return restore_; }

private:
    std::string device_;
    ButtonMap map_;
    int fd_ = -1;
    bool owns_fd_ = false;
    bool restore_ = false;
    bool eof_ = false;
    termios saved_{};
    std::vector<int> keys_;
};

}  // namespace teleaid
