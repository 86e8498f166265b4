#include "sections.hpp"

namespace teleaid::config_detail {

void read_source_section(Reader& r, const Section& s, Config& cfg) {
    SourceParams& p = cfg.source;
    r.only_keys(s, {"kind", "device", "path", "fps", "buffers", "paced", "trajectory"});
    int kind = static_cast<int>(p.kind);
    r.choice(s, "kind", kind, {"synthetic", "v4l2", "y4m", "pgm_dir"});
    p.kind = static_cast<SourceParams::Kind>(kind);
    r.string(s, "device", p.device);
    r.string(s, "path", p.path);
    r.integer(s, "fps", p.fps, 0, 1000);
    r.integer(s, "buffers", p.buffers, 2, 32);
    r.boolean(s, "paced", p.paced);
    r.string(s, "trajectory", p.trajectory);
}

}  // namespace teleaid::config_detail
