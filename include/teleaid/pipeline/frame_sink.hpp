// Where the display thread sends each frame after vision: the compositor on a framebuffer,
// a replay log, a recorder. Called on the display thread only, in frame order.
#pragma once

#include "teleaid/display/aid_frame.hpp"
#include "teleaid/image/frame.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

class FrameSink {
public:
    virtual ~FrameSink() = default;
    // Shows or records one frame. `frame.times` may be completed (compose, shown). An error is
    // reported by the pipeline once per kind and the pipeline carries on.
    virtual Result<void> consume(CapturedFrame& frame, const AidFrame& aid) = 0;
    // Called instead when no frame has arrived for a while (the camera is gone or stalled):
    // the sink may redraw the aid over the last picture it has, marked stale. `aid` is the
    // newest AidFrame with camera_ok = false.
    virtual void idle(const AidFrame& aid) { (void)aid; }
};

// Told of every processed frame on the vision thread, right after its vision step and before the
// frame is queued for the display: for an output that must see every processed frame (the
// display's newest-frame-wins may skip some) and must not wait for the display thread
// (telemetry to the robot controller). Must not block; the frame is valid only during the call.
class VisionObserver {
public:
    virtual ~VisionObserver() = default;
    virtual void processed(const CapturedFrame& frame, const AidFrame& aid) noexcept = 0;
};

}  // namespace teleaid
