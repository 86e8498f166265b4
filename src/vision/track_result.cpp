#include "teleaid/vision/track_result.hpp"

namespace teleaid {

const char* to_string(TrackerState s) {
    switch (s) {
        case TrackerState::kNotTracking: return "not_tracking";
        case TrackerState::kAcquire: return "acquire";
        case TrackerState::kTrack: return "track";
    }
    return "unknown";
}

}  // namespace teleaid
