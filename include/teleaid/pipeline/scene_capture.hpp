// The scene camera's own capture thread and ring (issue 12, paper §6.2): frames of a second,
// optional Source, never searched, handed to the display thread for layout "paper". Its loss,
// stall or absence never stops the wrist pipeline: the display asks for the newest scene picture
// on each frame it composes and gets either a picture or the sign to show in the scene's area.
//
// Ownership (as the wrist path's, image/frame.hpp): the Source owns every frame's pixels and
// only the scene thread calls it (start, grab, release, stop) while it runs. A grabbed frame
// goes through `to_display_` to the display thread, which holds at most one (the one shown)
// and hands every older one back through `returns_` (and the one shown too while the camera is
// lost, so a reopen is not held up); the scene thread releases those. stop()
// joins the thread, then itself releases every frame still in a ring or shown and only then
// stops the source, so no frame outlives its pool (FramePool refuses to free held frames too).
//
// Threading: start() and stop() from the owning thread; newest() and hand_back() from one
// display thread, which must not call them once stop() has begun.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "teleaid/capture/source.hpp"
#include "teleaid/image/yuv.hpp"
#include "teleaid/pipeline/spsc_ring.hpp"

namespace teleaid {

struct SceneCaptureOptions {
    // No new picture for this long: the scene's area shows "SCENE CAMERA LOST" (0: only when the
    // source fails). [scene_source] stall_ms.
    int stall_ms = 2000;
    // A live source that cannot start is retried after these waits ([scene_source] reopen_*_ms;
    // the one backoff policy, capture/backoff.hpp). A file or synthetic source that fails is lost.
    int backoff_min_ms = 100;
    int backoff_max_ms = 5000;
};

// What the display shows in the scene's area.
struct SceneShown {
    YCbCrView picture;           // empty: show `sign` instead
    const char* sign = nullptr;  // a string literal
};

class SceneCapture {
public:
    SceneCapture(std::unique_ptr<Source> source, SceneCaptureOptions options);
    ~SceneCapture();
    SceneCapture(const SceneCapture&) = delete;
    SceneCapture& operator=(const SceneCapture&) = delete;

    // Starts the scene thread, which starts the source (never fails: a source that cannot
    // start is the scene camera lost, logged, and for a live one retried).
    void start();
    // Joins the scene thread, releases every frame and stops the source. Call after the display
    // thread is done with newest() (the picture it returned is invalid afterwards).
    void stop();

    // Display thread: the newest picture (valid until the next newest(), hand_back() or stop()),
    // or the sign. Logs once when the camera is lost (failed, or no picture for stall_ms) and
    // once when it is back.
    SceneShown newest(std::int64_t now_ns);
    // Display thread: gives back the frame shown (the display no longer reads it).
    void hand_back();

    // Any thread.
    std::uint64_t frames() const { return frames_.load(std::memory_order_relaxed); }
    bool lost() const { return lost_shown_.load(std::memory_order_relaxed); }
    const Source& source() const { return *source_; }

private:
    void loop();
    // Scene thread: releases what the display handed back.
    void release_returned();
    // Scene thread: waits `ms` unless stop() is called meanwhile; false when it was.
    bool wait_ms(int ms);

    std::unique_ptr<Source> source_;
    SceneCaptureOptions options_;
    std::string name_;  // the source's description, for the log
    SpscRing<CapturedFrame> to_display_;
    SpscRing<CapturedFrame> returns_;
    std::thread thread_;
    std::atomic<bool> stop_{false};
    std::atomic<bool> failed_{false};  // the source failed for good; failure_ says why
    std::atomic<bool> ended_{false};   // a file source's end: its last picture stays
    std::string failure_;              // written before failed_ is set (release), read after (acquire)
    std::atomic<std::uint64_t> frames_{0};
    std::atomic<bool> lost_shown_{false};
    bool running_ = false;
    bool source_started_ = false;  // scene thread (and stop() after the join)

    // Display thread.
    CapturedFrame shown_;
    bool have_shown_ = false;
    std::int64_t last_new_ns_ = 0;  // when the display last got a new picture (or start)
    bool lost_ = false;
};

}  // namespace teleaid
