// The operator's settings on disk ([goal] state_file): the six aid toggles, tracking on/off and
// the two contrast controls, kept across restarts. Written atomically (image/atomic_file.hpp).
#pragma once

#include <string>

#include "teleaid/pipeline/operator_state.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

// The state file: [aid] the six toggles, [threshold] threshold_offset and min_contrast,
// [tracker] tracking. Unknown keys and out-of-range values are refused ("FILE:LINE: ...").
std::string state_to_toml(const OperatorState& state);
// Fills only what the text names into `state`; on error `state` is untouched.
Result<void> parse_state(const std::string& text, const std::string& file, OperatorState& state);

// "" : nothing is written. Otherwise the file, atomically.
Result<void> save_state_file(const std::string& file, const OperatorState& state);
// "" or a missing file: ok, nothing changes (first start). Corrupt: an error, `state` untouched.
Result<void> load_state_file(const std::string& file, OperatorState& state);

}  // namespace teleaid
