#include <cstdlib>

#include <systemd/sd-daemon.h>

#include "teleaid/service/notifier.hpp"

namespace teleaid {

ServiceNotifier::ServiceNotifier() {
    const char* socket = std::getenv("NOTIFY_SOCKET");
    active_ = socket != nullptr && *socket != '\0';
    std::uint64_t usec = 0;
    // 0 unsets nothing: the variables stay for a restarted child to read.
    if (active_ && sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = usec;
}

void ServiceNotifier::send(const std::string& state) {
    if (active_) sd_notify(0, state.c_str());
}

void ServiceNotifier::ready() { send("READY=1"); }
void ServiceNotifier::status(const std::string& text) { send("STATUS=" + text); }
void ServiceNotifier::watchdog() { send("WATCHDOG=1"); }
void ServiceNotifier::stopping() { send("STOPPING=1"); }
void ServiceNotifier::reloading() { send("RELOADING=1"); }

}  // namespace teleaid
