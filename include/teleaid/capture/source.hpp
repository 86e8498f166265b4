// Where frames come from: one interface for the V4L2 camera, Y4M and PGM files, and the
// synthetic camera. The pipeline's capture thread is the only caller.
//
// Contract: grab() waits up to `timeout_ms` for the next frame; the frame's pixels stay valid
// until release() is called with it, and at most buffer_count() frames may be held at once
// (grab() returns kStarved while all are held). A live source drops frames when nobody keeps
// up; a file source waits, so a replay sees every frame.
#pragma once

#include <optional>
#include <string>

#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/frame.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

enum class GrabStatus {
    kFrame,    // `out` holds a frame
    kTimeout,  // nothing arrived in time (a live source keeps going)
    kStarved,  // every buffer is held by the pipeline: release some first
    kEnd,      // a file source reached its end
};

// What the synthetic camera knows about a frame it made (for tests, replay logs and the bench).
struct FrameTruth {
    Transform T_camera_target = Transform::Identity();
    int rings_visible = 0;  // of the five, fully inside the image and not occluded
};

class Source {
public:
    virtual ~Source() = default;
    Source() = default;
    Source(const Source&) = delete;
    Source& operator=(const Source&) = delete;

    // Opens the device or file and starts streaming. Errors name the device or file.
    virtual Result<void> start() = 0;
    virtual void stop() = 0;

    // Device errors (a vanished camera) come back as an Error; the caller closes, waits and
    // calls start() again.
    virtual Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) = 0;
    virtual void release(const CapturedFrame& frame) = 0;

    virtual int buffer_count() const = 0;
    virtual int width() const = 0;
    virtual int height() const = 0;
    virtual bool live() const = 0;
    virtual std::string describe() const = 0;

    // Ground truth of a frame still held, where the source knows it.
    virtual std::optional<FrameTruth> truth(const CapturedFrame&) const { return std::nullopt; }
};

}  // namespace teleaid
