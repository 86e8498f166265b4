// [source]: where frames come from. Plain data, read by config and used by app/ to pick a Source.
#pragma once

#include <string>

namespace teleaid {

struct SourceParams {
    enum class Kind { synthetic, v4l2, y4m, pgm_dir };
    Kind kind = Kind::synthetic;
    std::string device = "/dev/video0";  // v4l2
    std::string path;                    // y4m file or PGM directory
    int fps = 60;                        // requested camera rate; pacing rate of file/synthetic sources
    int buffers = 4;                     // driver buffers (v4l2) or frames in the pool
    bool paced = true;                   // file/synthetic: hold each frame to its time, or run flat out
    std::string trajectory = "approach"; // synthetic: the scripted motion
};

}  // namespace teleaid
