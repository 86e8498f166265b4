// The embedded default config for tests whose results must not depend on the machine's speed.
#pragma once

#include "teleaid/config/config.hpp"

namespace teleaid::test {

// default_config() without the detector's per-frame time budget: the suite runs under the
// sanitizers (5-15x slower) on loaded machines, where a budget would cut detections short at
// random. The budget itself is tested on its own (Detector.TimeBudget*) and measured in
// bench_vision (BM_DetectCalibrationGrid).
inline Config config_without_time_budget() {
    Config c = default_config();
    c.detector.ccc.time_budget_ms = 0.0;
    return c;
}

}  // namespace teleaid::test
