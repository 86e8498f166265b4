// One reader per config section outside the vision core; each lives in section_<name>.cpp,
// next to nothing but the Reader, so a module's keys are found in one place.
#pragma once

#include "config_reader.hpp"

namespace teleaid::config_detail {

void read_source_section(Reader& r, const Section& s, Config& cfg);
void read_pipeline_section(Reader& r, const Section& s, Config& cfg);
void read_tracker_section(Reader& r, const Section& s, Config& cfg);
void read_display_section(Reader& r, const Section& s, Config& cfg);
void read_aid_section(Reader& r, const Section& s, Config& cfg);
void read_buttons_section(Reader& r, const Section& s, Config& cfg);
void read_goal_section(Reader& r, const Section& s, Config& cfg);
void read_service_section(Reader& r, const Section& s, Config& cfg);
void read_telemetry_section(Reader& r, const Section& s, Config& cfg);

}  // namespace teleaid::config_detail
