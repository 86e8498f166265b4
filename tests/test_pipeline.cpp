// The SPSC ring and the threaded pipeline: ordering, ownership of frames, newest-frame-wins.
// Built into the TSan run as well (TELEAID_TSAN=ON).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "support/test_config.hpp"
#include "teleaid/capture/y4m_source.hpp"
#include "teleaid/image/y4m.hpp"

#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/pipeline/pipeline.hpp"
#include "teleaid/pipeline/spsc_ring.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid {
namespace {

// Counts live objects to catch leaks and double destruction in the ring.
struct Tracked {
    static std::atomic<int> alive;
    std::uint64_t value = 0;
    bool valid = true;
    explicit Tracked(std::uint64_t v = 0) : value(v) { alive.fetch_add(1); }
    Tracked(const Tracked& o) : value(o.value) { alive.fetch_add(1); }
    Tracked(Tracked&& o) noexcept : value(o.value) { alive.fetch_add(1); }
    Tracked& operator=(const Tracked& o) = default;
    Tracked& operator=(Tracked&& o) noexcept = default;
    ~Tracked() {
        EXPECT_TRUE(valid) << "destroyed twice";
        valid = false;
        alive.fetch_sub(1);
    }
};
std::atomic<int> Tracked::alive{0};

TEST(SpscRing, FifoAndCapacity) {
    SpscRing<int> ring(3);
    EXPECT_EQ(ring.capacity(), 3u);
    EXPECT_TRUE(ring.empty());
    EXPECT_TRUE(ring.try_push(1));
    EXPECT_TRUE(ring.try_push(2));
    EXPECT_TRUE(ring.try_push(3));
    EXPECT_FALSE(ring.try_push(4)) << "a full ring refuses";
    EXPECT_EQ(ring.size(), 3u);
    int v = 0;
    ASSERT_TRUE(ring.try_pop(v));
    EXPECT_EQ(v, 1);
    EXPECT_TRUE(ring.try_push(4));
    for (int expect : {2, 3, 4}) {
        ASSERT_TRUE(ring.try_pop(v));
        EXPECT_EQ(v, expect);
    }
    EXPECT_FALSE(ring.try_pop(v));
}

TEST(SpscRing, DestroysWhatItHoldsExactlyOnce) {
    {
        SpscRing<Tracked> ring(4);
        ring.try_push(1u);
        ring.try_push(2u);
        ring.pop();
        EXPECT_EQ(Tracked::alive.load(), 1);
    }
    EXPECT_EQ(Tracked::alive.load(), 0);
}

TEST(SpscRing, TwoThreadStressKeepsOrderAndLosesNothing) {
    constexpr std::uint64_t kCount = 50'000;
    SpscRing<Tracked> ring(7);
    std::thread producer([&] {
        for (std::uint64_t i = 0; i < kCount; ++i)
            while (!ring.try_push(i)) std::this_thread::yield();
    });
    std::uint64_t expected = 0;
    bool in_order = true;
    while (expected < kCount) {
        if (Tracked* t = ring.front()) {
            in_order = in_order && t->value == expected;
            ++expected;
            ring.pop();
        } else {
            std::this_thread::yield();
        }
    }
    producer.join();
    EXPECT_TRUE(in_order);
    EXPECT_TRUE(ring.empty());
    EXPECT_EQ(Tracked::alive.load(), 0);
}

// A source over a few copies of one rendered frame. Live: a frame every `period`, dropped (and
// counted in the next frame's dropped_before) when every buffer is held. Not live: every frame
// waits for a free buffer.
class MemorySource : public Source {
public:
    MemorySource(const Image& image, int buffers, int frames, bool live, std::chrono::microseconds period)
        : image_(image),
          held_(static_cast<std::size_t>(buffers), false),
          frames_(frames),
          live_(live),
          period_(period) {}
    Result<void> start() override {
        next_ns_ = monotonic_ns();
        return {};
    }
    void stop() override {}
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override {
        if (sequence_ >= static_cast<std::uint64_t>(frames_)) return GrabStatus::kEnd;
        if (live_) {
            const std::int64_t now = monotonic_ns();
            if (now < next_ns_) {
                const std::int64_t wait = std::min<std::int64_t>(next_ns_ - now, timeout_ms * 1'000'000LL);
                std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
                if (monotonic_ns() < next_ns_) return GrabStatus::kTimeout;
            }
            next_ns_ += std::chrono::duration_cast<std::chrono::nanoseconds>(period_).count();
        }
        const int slot = free_slot();
        if (slot < 0) {
            if (!live_) return GrabStatus::kStarved;
            ++sequence_;  // the camera had nowhere to put it
            ++gap_;
            return GrabStatus::kTimeout;
        }
        std::lock_guard lock(mutex_);
        held_[static_cast<std::size_t>(slot)] = true;
        out = CapturedFrame{};
        out.luma = image_.view();
        out.buffer_index = slot;
        out.sequence = sequence_++;
        out.dropped_before = gap_;
        gap_ = 0;
        out.times.capture_ns = monotonic_ns();
        return GrabStatus::kFrame;
    }
    void release(const CapturedFrame& f) override {
        std::lock_guard lock(mutex_);
        EXPECT_TRUE(held_[static_cast<std::size_t>(f.buffer_index)]) << "released twice";
        held_[static_cast<std::size_t>(f.buffer_index)] = false;
        ++released_;
    }
    int buffer_count() const override { return static_cast<int>(held_.size()); }
    int width() const override { return image_.width(); }
    int height() const override { return image_.height(); }
    bool live() const override { return live_; }
    std::string describe() const override { return "memory"; }

    int held() {
        std::lock_guard lock(mutex_);
        int n = 0;
        for (bool h : held_) n += h;
        return n;
    }
    std::uint64_t released() {
        std::lock_guard lock(mutex_);
        return released_;
    }

private:
    int free_slot() {
        std::lock_guard lock(mutex_);
        for (std::size_t i = 0; i < held_.size(); ++i)
            if (!held_[i]) return static_cast<int>(i);
        return -1;
    }
    const Image& image_;
    std::mutex mutex_;  // the test's bookkeeping only: release() and grab() run on one thread anyway
    std::vector<bool> held_;
    int frames_;
    bool live_;
    std::chrono::microseconds period_;
    std::int64_t next_ns_ = 0;
    std::uint64_t sequence_ = 0;
    std::uint32_t gap_ = 0;
    std::uint64_t released_ = 0;
};

struct RecordingSink : FrameSink {
    std::vector<std::uint64_t> sequences;
    std::vector<bool> found;
    std::vector<bool> crosshairs;
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override {
        sequences.push_back(frame.sequence);
        found.push_back(aid.track.found);
        crosshairs.push_back(aid.aid.crosshairs);
        EXPECT_GE(frame.times.vision_end_ns, frame.times.vision_start_ns);
        EXPECT_GE(frame.times.vision_start_ns, frame.times.dequeue_ns);
        return {};
    }
};

struct PipelineTest : ::testing::Test {
    Config config = test::config_without_time_budget();
    Image image{config.camera.width, config.camera.height};
    void SetUp() override {
        SceneParams s;
        s.T_camera_target = make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 500));
        SyntheticRenderer(config.camera, config.target).render(s, image.mutable_view());
    }
};

TEST_F(PipelineTest, LosslessModeShowsEveryFrameInOrderAndReturnsEveryBuffer) {
    MemorySource source(image, 3, 40, false, std::chrono::microseconds(0));
    ASSERT_TRUE(source.start().ok());
    VisionStage vision(vision_stage_params(config));
    RecordingSink sink;
    FrameSink* sinks[] = {&sink};
    Pipeline pipeline(source, vision, sinks, config.pipeline, Pipeline::Mode::kLossless);
    ASSERT_TRUE(pipeline.start().ok());
    pipeline.wait_finished();
    pipeline.stop();
    ASSERT_EQ(sink.sequences.size(), 40u);
    for (std::size_t i = 0; i < sink.sequences.size(); ++i) EXPECT_EQ(sink.sequences[i], i);
    for (bool f : sink.found) EXPECT_TRUE(f);
    const PipelineStats st = pipeline.stats();
    EXPECT_EQ(st.captured, 40u);
    EXPECT_EQ(st.shown, 40u);
    EXPECT_EQ(st.dropped_vision + st.dropped_display + st.dropped_source, 0u);
    EXPECT_TRUE(st.finished);
    EXPECT_EQ(source.held(), 0);
    EXPECT_EQ(source.released(), 40u);
}

TEST_F(PipelineTest, SlowVisionShowsOnlyNewestFramesAndCountsTheSkipped) {
    // Frames every 2 ms, vision takes 10 ms: four of five frames must be skipped, and what is
    // shown must be fresh (never queued behind older frames).
    MemorySource source(image, 4, 150, true, std::chrono::microseconds(2000));
    VisionStage vision(vision_stage_params(config));
    RecordingSink sink;
    FrameSink* sinks[] = {&sink};
    Pipeline pipeline(source, vision, sinks, config.pipeline, Pipeline::Mode::kLive);
    pipeline.set_vision_delay_us(10'000);
    ASSERT_TRUE(source.start().ok());  // the camera's clock starts now
    ASSERT_TRUE(pipeline.start().ok());
    pipeline.wait_finished();
    pipeline.stop();
    const PipelineStats st = pipeline.stats();
    ASSERT_GT(sink.sequences.size(), 5u) << "captured " << st.captured << " processed " << st.processed
                                         << " dropped src " << st.dropped_source << " vis " << st.dropped_vision
                                         << " disp " << st.dropped_display;
    for (std::size_t i = 1; i < sink.sequences.size(); ++i) EXPECT_GT(sink.sequences[i], sink.sequences[i - 1]);
    EXPECT_LT(sink.sequences.size(), 60u);
    EXPECT_GT(st.dropped_vision + st.dropped_source, 60u);
    // Frames lost at the very end have no later frame to report them; all others are counted.
    EXPECT_LE(st.captured + st.dropped_source, 150u);
    EXPECT_GE(st.captured + st.dropped_source, 140u) << "every frame is either captured or counted as lost";
    EXPECT_EQ(st.processed + st.dropped_vision, st.captured);
    // Never a queue: a queue behind a slow stage would hand on consecutive frames; newest-wins
    // skips the frames captured during each 10 ms step (about four at 2 ms). Judged on the
    // sequence gaps, not on wall-clock ages, so a slow machine (or TSan) cannot fake a pass or
    // a failure.
    std::vector<std::uint64_t> gaps;
    for (std::size_t i = 1; i < sink.sequences.size(); ++i) gaps.push_back(sink.sequences[i] - sink.sequences[i - 1]);
    std::sort(gaps.begin(), gaps.end());
    EXPECT_GE(gaps[gaps.size() / 2], 3u) << "median gap between shown frames " << gaps[gaps.size() / 2];
    EXPECT_EQ(source.held(), 0);
}

// A recording damaged at frame `kBad` in one of the ways a real file breaks.
enum class Damage { kBadFrameMarker, kGarbageBetweenFrames, kEofInFrameHeader, kFrameCutShort };

struct DamagedRecordingCase {
    Damage damage;
    Pipeline::Mode mode;
};

std::string case_name(const ::testing::TestParamInfo<DamagedRecordingCase>& info) {
    static const char* const damage[] = {"BadFrameMarker", "GarbageBetweenFrames", "EofInFrameHeader", "FrameCutShort"};
    return std::string(damage[static_cast<int>(info.param.damage)]) +
           (info.param.mode == Pipeline::Mode::kLive ? "Live" : "Lossless");
}

struct DamagedRecordingTest : PipelineTest, ::testing::WithParamInterface<DamagedRecordingCase> {};

// Issue 16, item 1: a damaged frame ended in a source restart that freed the frame pool while
// vision still sampled rings in its frames (use after free), then replayed the file forever.
// Now the error ends the stream: every earlier frame is shown, the error names the file and
// frame, and the pipeline finishes. ASan (the test build) catches any read of a freed frame.
TEST_P(DamagedRecordingTest, EndsTheStreamWithTheErrorAndNoFrameOutlivesItsPool) {
    constexpr int kFrames = 12;
    constexpr int kBad = 7;
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    const std::string path = (std::filesystem::temp_directory_path() /
                              ("teleaid_damaged_" + std::to_string(::getpid()) + "_" + name + ".y4m"))
                                 .string();
    {
        auto writer = Y4mWriter::create(path, image.width(), image.height(), 1000, 1);
        ASSERT_TRUE(writer.ok());
        for (int k = 0; k < kFrames; ++k) ASSERT_TRUE(writer.value()->write_frame(image.view()).ok());
        ASSERT_TRUE(writer.value()->close().ok());
    }
    std::string bytes;
    {
        std::ifstream in(path, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    const std::size_t header = bytes.find('\n') + 1;
    const std::size_t frame_bytes = (bytes.size() - header) / kFrames;
    const std::size_t bad_at = header + kBad * frame_bytes;
    ASSERT_EQ(bytes.compare(bad_at, 5, "FRAME"), 0);
    switch (GetParam().damage) {
        case Damage::kBadFrameMarker: bytes[bad_at + 4] = 'X'; break;
        case Damage::kGarbageBetweenFrames: bytes.insert(bad_at, "garbage\n"); break;
        case Damage::kEofInFrameHeader: bytes.resize(bad_at + 3); break;
        case Damage::kFrameCutShort: bytes.resize(bad_at + frame_bytes - 100); break;
    }
    {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out << bytes;
    }
    FileSourceOptions o;
    o.path = path;
    o.buffers = 3;
    o.paced = false;
    Y4mSource source(o);
    ASSERT_TRUE(source.start().ok());
    VisionStage vision(vision_stage_params(config));
    RecordingSink sink;
    FrameSink* sinks[] = {&sink};
    Pipeline pipeline(source, vision, sinks, config.pipeline, GetParam().mode);
    ASSERT_TRUE(pipeline.start().ok());
    // Bounded: the old restart loop never finished.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!pipeline.stats().finished && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const PipelineStats st = pipeline.stats();
    pipeline.stop();
    source.stop();
    // Every frame came back before the stop: the source starts again cleanly.
    EXPECT_TRUE(source.start().ok());
    source.stop();
    std::filesystem::remove(path);
    ASSERT_TRUE(st.finished) << "the stream did not end at the damaged frame";
    EXPECT_TRUE(st.source_failed);
    EXPECT_TRUE(pipeline.source_failed());
    EXPECT_NE(pipeline.source_error().find(path), std::string::npos) << pipeline.source_error();
    EXPECT_NE(pipeline.source_error().find("frame " + std::to_string(kBad)), std::string::npos)
        << pipeline.source_error();
    EXPECT_EQ(st.captured, static_cast<std::uint64_t>(kBad));
    EXPECT_EQ(st.source_errors, 1u);
    for (std::size_t i = 1; i < sink.sequences.size(); ++i) EXPECT_GT(sink.sequences[i], sink.sequences[i - 1]);
    if (GetParam().mode == Pipeline::Mode::kLossless) {
        ASSERT_EQ(sink.sequences.size(), static_cast<std::size_t>(kBad));
        for (bool f : sink.found) EXPECT_TRUE(f);
    }
}

INSTANTIATE_TEST_SUITE_P(Pipeline, DamagedRecordingTest,
                         ::testing::Values(DamagedRecordingCase{Damage::kBadFrameMarker, Pipeline::Mode::kLossless},
                                           DamagedRecordingCase{Damage::kGarbageBetweenFrames,
                                                                Pipeline::Mode::kLossless},
                                           DamagedRecordingCase{Damage::kEofInFrameHeader, Pipeline::Mode::kLossless},
                                           DamagedRecordingCase{Damage::kFrameCutShort, Pipeline::Mode::kLossless},
                                           DamagedRecordingCase{Damage::kBadFrameMarker, Pipeline::Mode::kLive},
                                           DamagedRecordingCase{Damage::kFrameCutShort, Pipeline::Mode::kLive}),
                         case_name);

TEST_F(PipelineTest, CommandsReachVisionWithinAFrame) {
    MemorySource source(image, 3, 400, false, std::chrono::microseconds(0));
    ASSERT_TRUE(source.start().ok());
    VisionStage vision(vision_stage_params(config));
    RecordingSink sink;
    FrameSink* sinks[] = {&sink};
    Pipeline pipeline(source, vision, sinks, config.pipeline, Pipeline::Mode::kLossless);
    ASSERT_TRUE(config.aid.crosshairs);
    ASSERT_TRUE(pipeline.post_command({Command::kToggleCrosshairs, monotonic_ns()}));
    ASSERT_TRUE(pipeline.post_command({Command::kSaveGoal, monotonic_ns()}));  // no goal yet: nothing to save
    ASSERT_TRUE(pipeline.post_command({Command::kSetGoalToObject, monotonic_ns()}));
    ASSERT_TRUE(pipeline.post_command({Command::kSaveGoal, monotonic_ns()}));
    ASSERT_TRUE(pipeline.start().ok());
    pipeline.wait_finished();
    pipeline.stop();
    ASSERT_FALSE(sink.crosshairs.empty());
    EXPECT_FALSE(sink.crosshairs.front()) << "the toggle was applied before the first frame";
    std::vector<HousekeepingRequest::Kind> kinds;
    HousekeepingRequest r;
    while (pipeline.poll_housekeeping(r)) kinds.push_back(r.kind);
    // The toggle's settings are saved; saving without a goal only says so; then the goal is set and saved.
    using K = HousekeepingRequest::Kind;
    EXPECT_EQ(kinds, (std::vector<K>{K::kSaveState, K::kLog, K::kLog, K::kSaveGoal}));
}

TEST_F(PipelineTest, VisionStageComparesWithTheGoalAndSaysWhenWithinTolerance) {
    VisionStage vision(vision_stage_params(config));
    CapturedFrame frame;
    frame.luma = image.view();
    frame.times.capture_ns = monotonic_ns();
    AidFrame aid;
    vision.process(frame, aid);
    ASSERT_TRUE(aid.track.found);
    EXPECT_FALSE(aid.has_error) << "no goal yet";
    const auto request = vision.apply({Command::kSetGoalToCurrent, 0});
    ASSERT_TRUE(request.has_value());
    ASSERT_TRUE(request->state.goal.has_value()) << request->message;
    frame.times.capture_ns += 16'000'000;
    vision.process(frame, aid);
    ASSERT_TRUE(aid.has_error);
    EXPECT_LT(aid.error.translation_mm.norm(), 0.05);
    EXPECT_TRUE(aid.within_tolerance);
    Goal far = *request->state.goal;
    far.T_camera_target = make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 480));
    vision.set_goal(far);
    frame.times.capture_ns += 16'000'000;
    vision.process(frame, aid);
    EXPECT_NEAR(std::abs(aid.error.translation_mm.z()), 20.0, 0.1);
    EXPECT_FALSE(aid.within_tolerance);
}

}  // namespace
}  // namespace teleaid
