// One reader per config section outside the vision core, in the section_*.cpp files (a module's
// keys in one place, next to nothing but the Reader).
#pragma once

#include "config_reader.hpp"

namespace teleaid::config_detail {

void read_source_section(Reader& r, const Section& s, Config& cfg);
// [scene_source]: [source]'s keys plus the scene camera's size and place.
void read_scene_source_section(Reader& r, const Section& s, Config& cfg);
void read_pipeline_section(Reader& r, const Section& s, Config& cfg);
void read_tracker_section(Reader& r, const Section& s, Config& cfg);
void read_display_section(Reader& r, const Section& s, Config& cfg);
void read_aid_section(Reader& r, const Section& s, Config& cfg);
void read_buttons_section(Reader& r, const Section& s, Config& cfg);
void read_goal_section(Reader& r, const Section& s, Config& cfg);
void read_service_section(Reader& r, const Section& s, Config& cfg);
void read_telemetry_section(Reader& r, const Section& s, Config& cfg);
// After [goal] (the results default to its state directory).
void read_trials_section(Reader& r, const Section& s, Config& cfg);
// After [source] and [service]: the deprecated [service] retry_* names of [source] reopen_*.
void read_deprecated_retry_keys(Reader& r, const Section& source, const Section& service, Config& cfg);

}  // namespace teleaid::config_detail
