// The live pipeline (docs/DESIGN.md "Data flow"): capture, vision and display, each on its own
// thread, connected by SPSC rings of frame handles; buffers are never copied.
//
//   capture ──ring──▶ vision ──ring──▶ display ──▶ sinks
//      ▲                 │                │
//      └──return rings───┴────────────────┘      input ──commands ring──▶ vision
//                                                 vision ──housekeeping ring──▶ caller
//
// A source error (a damaged recording, a camera that a ReopeningSource could not hide) ends the
// stream like kEnd: every frame still in flight is shown and returned, then the pipeline
// finishes and source_error() says why. The pipeline never stops or restarts the source; its
// owner does that after stop(), when no frame is held.
//
// Frame ownership: a frame grabbed from the Source is owned by whichever stage holds its handle;
// every frame goes back to the capture thread through a return ring, and only the capture
// thread calls Source::release(). In Mode::kLive the newest frame wins: a stage that finds
// several frames waiting takes the newest and returns the others (counted as dropped), so
// latency never builds up. In Mode::kLossless (replays of files) every stage waits instead,
// and every frame is processed and shown in order.
//
// Threads wait on futex-backed std::atomic counters (C++20 wait/notify): no locks, no
// allocation, no busy spinning in the steady state.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "teleaid/capture/source.hpp"
#include "teleaid/pipeline/frame_sink.hpp"
#include "teleaid/pipeline/pipeline_params.hpp"
#include "teleaid/pipeline/spsc_ring.hpp"
#include "teleaid/pipeline/vision_stage.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

struct PipelineStats {
    std::uint64_t captured = 0;         // frames grabbed from the source
    std::uint64_t processed = 0;        // frames through vision
    std::uint64_t shown = 0;            // frames through the sinks
    std::uint64_t dropped_source = 0;   // lost before capture (sequence gaps: camera or driver)
    std::uint64_t dropped_vision = 0;   // skipped because vision was busy with an older frame
    std::uint64_t dropped_display = 0;  // processed but not shown, a newer one was ready
    std::uint64_t source_errors = 0;    // grab errors (a vanished camera)
    std::uint64_t sink_errors = 0;
    std::int64_t last_shown_ns = 0;                   // CLOCK_MONOTONIC of the last frame through the sinks
    std::int64_t last_captured_ns = 0;                // of the last frame grabbed
    std::int64_t capture_alive_ns = 0;                // the capture thread's last turn (it runs every few ms)
    TrackerState state = TrackerState::kNotTracking;  // of the last frame shown
    bool found = false;                               // a pose on the last frame shown
    bool degraded = false;
    bool finished = false;       // the source ended and every frame has been shown
    bool source_failed = false;  // … because of a source error (source_error() says which)
};

class Pipeline {
public:
    enum class Mode { kLive, kLossless };

    // Borrows everything; all must outlive the pipeline. The source must already be started.
    // `observer` (optional) is told of every processed frame on the vision thread.
    Pipeline(Source& source, VisionStage& vision, std::span<FrameSink* const> sinks, const PipelineParams& params,
             Mode mode, VisionObserver* observer = nullptr);
    ~Pipeline();
    Pipeline(const Pipeline&) = delete;
    Pipeline& operator=(const Pipeline&) = delete;

    // Starts the three threads. Affinity and SCHED_FIFO failures are logged, not fatal.
    Result<void> start();
    // Stops and joins the threads; every frame held is returned to the source.
    void stop();
    // Blocks until the source has ended and the last frame has been shown (file sources).
    void wait_finished();
    // After the stream has finished (or stop()): whether a source error ended it, and its
    // message (naming the file or device and the frame).
    bool source_failed() const;
    std::string source_error() const;

    // From one input thread only (the commands ring has a single producer). False when full.
    bool post_command(const CommandEvent& event);
    // From one housekeeping thread only: requests the vision thread made (goal saves …), and
    // a goal loaded from a file for the vision thread to use (nullopt: no goal).
    bool poll_housekeeping(HousekeepingRequest& out);
    bool post_goal(const std::optional<Goal>& goal);

    PipelineStats stats() const;

    // Testing: the vision thread sleeps this long per frame (to show that old frames are dropped).
    void set_vision_delay_us(int us) { vision_delay_us_.store(us, std::memory_order_relaxed); }

private:
    struct Shown {
        CapturedFrame frame;
        AidFrame aid;
    };
    // A counter a consumer sleeps on until the producer rings it (futex; no lock).
    struct alignas(64) Doorbell {
        std::atomic<std::uint32_t> value{0};
        void ring() {
            value.fetch_add(1, std::memory_order_release);
            value.notify_all();
        }
    };

    void capture_loop();
    void end_of_stream();  // capture: no more frames; give buffers back until the others finish
    void vision_loop();
    void display_loop();
    void give_back_returns();
    void configure_thread(int cpu, const char* name);

    Source& source_;
    VisionStage& vision_;
    std::vector<FrameSink*> sinks_;
    VisionObserver* observer_ = nullptr;
    PipelineParams params_;
    Mode mode_;

    SpscRing<CapturedFrame> to_vision_;
    SpscRing<Shown> to_display_;
    SpscRing<CapturedFrame> vision_returns_;
    SpscRing<CapturedFrame> display_returns_;
    SpscRing<CommandEvent> commands_;
    SpscRing<HousekeepingRequest> housekeeping_;
    SpscRing<std::optional<Goal>> goals_;
    Doorbell vision_bell_;   // a frame for vision, or stop
    Doorbell display_bell_;  // a frame for display, or stop
    Doorbell capture_bell_;  // a frame returned or a slot freed
    Doorbell finished_bell_;

    std::atomic<bool> stop_{false};
    std::atomic<bool> source_ended_{false};
    std::atomic<bool> vision_ended_{false};
    std::atomic<bool> finished_{false};
    // Written by the capture thread before source_ended_ (release); read once finished_ is seen.
    std::string source_error_;
    std::atomic<int> vision_delay_us_{0};
    std::atomic<int> held_{0};  // frames out of the source

    // Statistics, each written by one thread.
    std::atomic<std::uint64_t> captured_{0}, processed_{0}, shown_{0}, dropped_source_{0}, dropped_vision_{0},
        dropped_display_{0}, source_errors_{0}, sink_errors_{0};
    std::atomic<std::int64_t> last_shown_ns_{0}, last_captured_ns_{0}, capture_alive_ns_{0};
    std::atomic<std::uint8_t> last_state_{0};
    std::atomic<std::uint8_t> last_found_{0};

    std::thread capture_, vision_thread_, display_;
    bool running_ = false;
};

}  // namespace teleaid
