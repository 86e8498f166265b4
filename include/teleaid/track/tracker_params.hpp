// [tracker]: the ACQUIRE/TRACK state machine (paper §4.6).
#pragma once

namespace teleaid {

struct TrackerParams {
    // The window searched where refining from the profile fails.
    double window_scale = 2.5;     // window half-size = scale × ring radius + prediction uncertainty (px)
    double min_window_px = 24.0;   // smallest window half-size
    double max_window_px = 160.0;  // largest window half-size
    double alpha = 0.85;           // α–β–γ filter gains of each CCC's image position
    double beta = 0.5;
    double gamma = 0.25;  // acceleration gain (α–β–γ); 0: constant velocity
    int rays = 16;        // rays per CCC in TRACK (ACQUIRE uses [ccc] rays)
    // TRACK first refines each CCC from its last ray profile, moved by the prediction, with no
    // window search (CccExtractor::track); false: always search the window.
    bool profile_tracking = true;
    // TRACK measures a CCC smeared by motion (or blurred past its threshold) by point symmetry
    // (vision/blurred_ccc.hpp) where the paths above fail or the streak is long; false: never.
    bool symmetry_path = true;
    // A pose resting on rings smeared longer than this (px) is not reported: tracking goes on.
    // With the card's edges kept out of the symmetry measurement the rotation error stays
    // under 0.7° up to 60 px/frame at half-frame exposure (30 px streaks); past 40 px no
    // sequence measured it (README, "Under a real camera's exposure"). A wrong pose is worse
    // than none.
    double max_trusted_streak_px = 40.0;
};

}  // namespace teleaid
