// Where commands come from: one interface for the GPIO button panel, the keyboard and a script.
//
// Threads: one input thread owns a source and calls start(), wait() and stop(); wake() is the
// only call allowed from any other thread (or a signal handler): it makes the current or the
// next wait() return kWoken at once, so the owner can look at its stop flag and leave.
//
// Shutdown of the input thread:  stop_flag = true; source.wake(); thread.join();
#pragma once

#include <string>
#include <vector>

#include "teleaid/input/command.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

enum class WaitStatus {
    kCommands,  // one or more commands were appended to `out`
    kTimeout,   // nothing within the timeout (or an interrupted wait: EINTR)
    kWoken,     // wake() was called
    kEnd,       // the source has nothing more, ever (a script's end, EOF on a keyboard pipe)
};

// An eventfd another thread or a signal handler can poke (write is async-signal-safe).
class Waker {
public:
    Waker();
    ~Waker();
    Waker(const Waker&) = delete;
    Waker& operator=(const Waker&) = delete;

    bool valid() const { return fd_ >= 0; }
    int fd() const { return fd_; }  // readable after wake(); poll it with the source's fds
    void wake();
    // Reads the count back to zero; true when wake() had been called.
    bool drain();

private:
    int fd_ = -1;
};

class CommandSource {
public:
    CommandSource() = default;
    virtual ~CommandSource() = default;
    CommandSource(const CommandSource&) = delete;
    CommandSource& operator=(const CommandSource&) = delete;

    // Opens the device or file. An error is reported for the caller to log; a GPIO source
    // keeps working without what failed and retries it from wait() (so a panel plugged in or
    // freed later comes back); the other sources are unusable after an error.
    virtual Result<void> start() = 0;
    // Releases the device (and restores the terminal). Idempotent; the destructor calls it.
    virtual void stop() = 0;

    // Blocks up to `timeout_ms` (< 0: no limit) for commands, appended to `out` in time order.
    // Device failures (a chip gone away) come back as an Error, reported once; the source
    // then retries as after start(); commands appended to `out` before the error are valid.
    virtual Result<WaitStatus> wait(int timeout_ms, std::vector<CommandEvent>& out) = 0;

    // Any thread, async-signal-safe.
    void wake() { waker_.wake(); }
    virtual std::string describe() const = 0;

protected:
    Waker waker_;
};

}  // namespace teleaid
