// The service manager's notification socket (sd_notify): READY, STATUS, WATCHDOG, STOPPING.
// Outside systemd ($NOTIFY_SOCKET unset) every call is a cheap no-op.
#pragma once

#include <cstdint>
#include <string>

namespace teleaid {

class ServiceNotifier {
public:
    ServiceNotifier();
    // True when a service manager listens ($NOTIFY_SOCKET is set).
    bool active() const { return active_; }
    // The watchdog interval the manager asked for, or 0 when it asked for none.
    std::uint64_t watchdog_usec() const { return watchdog_usec_; }

    void ready();
    void status(const std::string& text);
    void watchdog();
    void stopping();
    void reloading();

private:
    void send(const std::string& state);
    bool active_ = false;
    std::uint64_t watchdog_usec_ = 0;
};

}  // namespace teleaid
