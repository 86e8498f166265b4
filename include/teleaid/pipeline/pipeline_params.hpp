// [pipeline]: threads, rings and real-time settings of the live pipeline.
#pragma once

namespace teleaid {

struct PipelineParams {
    int ring_capacity = 4;  // slots in each SPSC ring (the newest frame wins when they fill)
    int capture_cpu = -1;   // CPU to pin each stage thread to; -1 leaves it to the kernel
    int vision_cpu = -1;
    int display_cpu = -1;
    int realtime_priority = 0;  // SCHED_FIFO priority of the stage threads; 0 keeps SCHED_OTHER
    bool lock_memory = false;   // mlockall(MCL_CURRENT | MCL_FUTURE) at start
};

}  // namespace teleaid
