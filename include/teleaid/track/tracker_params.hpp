// [tracker]: the ACQUIRE/TRACK state machine (paper §4.6).
#pragma once

namespace teleaid {

struct TrackerParams {
    double window_scale = 2.5;         // window half-size = scale × ring radius + prediction uncertainty
    double min_window_px = 24.0;       // smallest window half-size
    double max_window_px = 160.0;      // largest window half-size
    double alpha = 0.85;               // α–β filter gains of each CCC's image position
    double beta = 0.5;
    double max_jump_rel = 0.6;         // a found CCC moving more than this × ring radius from the prediction is refused
    int degraded_frames_max = 30;      // frames a 4-of-5 pose may go on before a full acquire is forced
};

}  // namespace teleaid
