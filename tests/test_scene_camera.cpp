// The live scene camera (issue 12 part 1, paper §6.2): [scene_source] parsing, its colour
// layouts (YUYV, NV12, 4:2:0) drawn in colour at an integer scale, its own capture thread whose
// failure or stall never stops the wrist pipeline, the lifetime of its frames, and the
// synthetic scene camera's picture.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/log_capture.hpp"
#include "support/screen.hpp"
#include "support/test_config.hpp"
#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/reopening_source.hpp"
#include "teleaid/capture/synthetic_scene_source.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/capture/y4m_source.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/image/yuv.hpp"
#include "teleaid/pipeline/pipeline.hpp"
#include "teleaid/pipeline/scene_capture.hpp"
#include "teleaid/sim/scene_view.hpp"

namespace teleaid {
namespace {

using namespace std::chrono_literals;

int count_of(const std::string& text, const std::string& what) {
    int n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
    return n;
}

// ---------------------------------------------------------------- [scene_source]

TEST(SceneConfig, AbsentMeansNoSceneCameraAndPresentReadsItsOwnKeys) {
    auto none = parse_config("", "n.toml");
    ASSERT_TRUE(none.ok()) << none.message();
    EXPECT_FALSE(none->scene_source.enabled);

    auto c = parse_config(
        "[source]\nkind = \"synthetic\"\nfps = 50\ntrajectory = \"approach\"\n"
        "[scene_source]\nkind = \"y4m\"\npath = \"scene.y4m\"\nwidth = 320\nheight = 240\nfps = 25\n"
        "stall_ms = 300\nreopen_min_ms = 50\n",
        "s.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    const SceneSourceParams& s = c->scene_source;
    EXPECT_TRUE(s.enabled);
    EXPECT_EQ(s.source.kind, SourceParams::Kind::y4m);
    EXPECT_EQ(s.source.path, "scene.y4m");
    EXPECT_EQ(s.width, 320);
    EXPECT_EQ(s.height, 240);
    EXPECT_EQ(s.source.fps, 25);
    EXPECT_EQ(s.source.stall_ms, 300);
    EXPECT_EQ(s.source.reopen_min_ms, 50);
    // Its own values, not [source]'s; the trajectory follows the wrist camera's unless given.
    EXPECT_EQ(c->source.fps, 50);
    EXPECT_EQ(c->source.kind, SourceParams::Kind::synthetic);
    EXPECT_EQ(s.source.trajectory, "approach");
    EXPECT_DOUBLE_EQ(s.behind_mm, 1200.0);
    EXPECT_DOUBLE_EQ(s.right_mm, 1100.0);
}

TEST(SceneConfig, EveryMalformedKeyNamesFileLineAndKey) {
    auto c = parse_config(
        "[scene_source]\n"
        "kind = \"webcam\"\n"        // 2
        "fps = \"fast\"\n"           // 3
        "width = 7\n"                // 4
        "pixel_format = \"RGB3\"\n"  // 5
        "prerender = 10\n"           // 6: the scene camera renders every frame
        "[source]\n"
        "fps = 30\n",
        "scene.toml");
    ASSERT_FALSE(c.ok());
    const std::string m = c.message();
    EXPECT_NE(m.find("scene.toml:2: key 'scene_source.kind'"), std::string::npos) << m;
    EXPECT_NE(m.find("scene.toml:3: key 'scene_source.fps'"), std::string::npos) << m;
    EXPECT_NE(m.find("scene.toml:4: key 'scene_source.width'"), std::string::npos) << m;
    EXPECT_NE(m.find("scene.toml:5: key 'scene_source.pixel_format'"), std::string::npos) << m;
    EXPECT_NE(m.find("scene.toml:6: unknown key 'scene_source.prerender'"), std::string::npos) << m;

    auto b = parse_config("[scene_source]\nbuffers = 2\nreopen_min_ms = 500\nreopen_max_ms = 100\n", "b.toml");
    ASSERT_FALSE(b.ok());
    EXPECT_NE(b.message().find("b.toml:4: key 'scene_source.reopen_max_ms': must be >= scene_source.reopen_min_ms"),
              std::string::npos)
        << b.message();
    auto b2 = parse_config("[scene_source]\nbuffers = 2\n", "b2.toml");
    ASSERT_FALSE(b2.ok());
    EXPECT_NE(b2.message().find("b2.toml:2: key 'scene_source.buffers': must be >= 3"), std::string::npos)
        << b2.message();
    // A live camera needs the stall to come back from vanishing (files and the synthetic one do not).
    auto b3 = parse_config("[scene_source]\nkind = \"v4l2\"\nstall_ms = 0\n", "b3.toml");
    ASSERT_FALSE(b3.ok());
    EXPECT_NE(b3.message().find("b3.toml:3: key 'scene_source.stall_ms': must be > 0 for a V4L2 scene camera"),
              std::string::npos)
        << b3.message();
    EXPECT_TRUE(parse_config("[scene_source]\nkind = \"y4m\"\npath = \"s.y4m\"\nstall_ms = 0\n", "b4.toml").ok());
}

// ---------------------------------------------------------------- colour layouts

using test::Screen;

// A 640x480 scene of four colour bands of 2x2-constant chroma, in the three camera layouts.
// Known colours (full-range BT.601): pure red Y 76 Cb 85 Cr 255, green Y 150 Cb 44 Cr 21, blue
// Y 29 Cb 255 Cr 107, white Y 255 Cb 128 Cr 128, each within a grey level of the RGB primary.
struct Band {
    std::uint8_t y, cb, cr;
    Rgb rgb;
};
constexpr Band kBands[4] = {{76, 85, 255, {254, 0, 0}},
                            {150, 44, 21, {0, 255, 1}},
                            {29, 255, 107, {0, 0, 255}},
                            {255, 128, 128, {255, 255, 255}}};
constexpr int kW = 640, kH = 480;
int band_of(int x) { return x * 4 / kW; }

std::vector<std::uint8_t> make_i420() {
    std::vector<std::uint8_t> b(kW * kH + 2 * (kW / 2) * (kH / 2));
    std::uint8_t *cb = b.data() + kW * kH, *cr = cb + (kW / 2) * (kH / 2);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) b[y * kW + x] = kBands[band_of(x)].y;
    for (int y = 0; y < kH / 2; ++y)
        for (int x = 0; x < kW / 2; ++x) {
            cb[y * (kW / 2) + x] = kBands[band_of(2 * x)].cb;
            cr[y * (kW / 2) + x] = kBands[band_of(2 * x)].cr;
        }
    return b;
}

constexpr int kPadded = kW + 64;  // bytesperline with padding, as drivers give
std::vector<std::uint8_t> make_nv12() {
    std::vector<std::uint8_t> b(static_cast<std::size_t>(kPadded) * kH * 3 / 2, 0xEE);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) b[y * kPadded + x] = kBands[band_of(x)].y;
    std::uint8_t* uv = b.data() + kPadded * kH;
    for (int y = 0; y < kH / 2; ++y)
        for (int x = 0; x < kW / 2; ++x) {
            uv[y * kPadded + 2 * x] = kBands[band_of(2 * x)].cb;
            uv[y * kPadded + 2 * x + 1] = kBands[band_of(2 * x)].cr;
        }
    return b;
}

std::vector<std::uint8_t> make_yuyv() {
    std::vector<std::uint8_t> b(static_cast<std::size_t>(2 * kPadded) * kH, 0xEE);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; x += 2) {
            std::uint8_t* p = b.data() + y * 2 * kPadded + 2 * x;
            const Band& k = kBands[band_of(x)];
            p[0] = k.y, p[1] = k.cb, p[2] = k.y, p[3] = k.cr;
        }
    return b;
}

// Every scene pixel outside the wrist view, at 2x, is its band's colour.
void expect_bands_at_twice_the_size(const YCbCrView& view, const char* what) {
    SCOPED_TRACE(what);
    const Config config = default_config();
    DisplayParams d = config.display;
    d.layout = DisplayParams::Layout::paper;
    Compositor c(d, config.camera, config.target);
    c.set_scene(view);
    Screen screen(1280, 1024);
    AidFrame aid;
    c.draw(ImageView{}, aid, screen.view);
    ASSERT_EQ(c.layout().scene_scale, 2);
    int wrong = 0, near_primary = 0, checked = 0;
    for (int y = 0; y < 960; ++y)
        for (int x = 0; x < 1280; ++x) {
            if (x >= 640 && y < 480) continue;  // the wrist view
            const Band& k = kBands[band_of(x / 2)];
            wrong += screen.at(x, y) != pack_colour(screen.view.format, rgb_from_ycbcr(k.y, k.cb, k.cr));
            const std::uint32_t p = screen.at(x, y);
            const int r = (p >> 16) & 0xFF, g = (p >> 8) & 0xFF, b = p & 0xFF;  // xrgb8888
            near_primary += std::abs(r - k.rgb.r) <= 2 && std::abs(g - k.rgb.g) <= 2 && std::abs(b - k.rgb.b) <= 2;
            ++checked;
        }
    EXPECT_EQ(wrong, 0);
    EXPECT_EQ(near_primary, checked);
}

TEST(SceneColour, YuyvNv12AndI420AreDrawnInTheirColoursAtTwiceTheSize) {
    const auto i420 = make_i420();
    const auto nv12 = make_nv12();
    const auto yuyv = make_yuyv();
    const std::uint8_t* cb = i420.data() + kW * kH;
    expect_bands_at_twice_the_size(YCbCrView::i420(i420.data(), cb, cb + (kW / 2) * (kH / 2), kW, kH, kW, kW / 2),
                                   "I420");
    expect_bands_at_twice_the_size(YCbCrView::nv12(nv12.data(), nv12.data() + kPadded * kH, kW, kH, kPadded), "NV12");
    expect_bands_at_twice_the_size(YCbCrView::yuyv(yuyv.data(), kW, kH, 2 * kPadded), "YUYV");
}

// The general path (pixels other than 32-bit): RGB565 and RGB888 get the same colours, packed.
TEST(SceneColour, NarrowerPixelFormatsGetTheSameColoursPacked) {
    const auto nv12 = make_nv12();
    const YCbCrView view = YCbCrView::nv12(nv12.data(), nv12.data() + kPadded * kH, kW, kH, kPadded);
    const Config config = default_config();
    DisplayParams d = config.display;
    d.layout = DisplayParams::Layout::paper;
    for (const PixelFormat format : {pixel_format_rgb565(), pixel_format_rgb888()}) {
        SCOPED_TRACE(format.bytes_per_pixel);
        std::vector<std::uint8_t> pixels(static_cast<std::size_t>(1280) * 1024 * format.bytes_per_pixel);
        PixelView screen{pixels.data(), 1280, 1024, 1280 * format.bytes_per_pixel, format};
        Compositor c(d, config.camera, config.target);
        c.set_scene(view);
        AidFrame aid;
        c.draw(ImageView{}, aid, screen);
        int wrong = 0;
        for (int y = 480; y < 960; y += 3)
            for (int x = 0; x < 1280; ++x) {
                const Band& k = kBands[band_of(x / 2)];
                wrong += load_pixel(screen.at(x, y), format.bytes_per_pixel) !=
                         pack_colour(format, rgb_from_ycbcr(k.y, k.cb, k.cr));
            }
        EXPECT_EQ(wrong, 0);
    }
}

TEST(SceneColour, SamplesOfEachLayoutReadBackTheirKnownColours) {
    const auto nv12 = make_nv12();
    const auto yuyv = make_yuyv();
    const YCbCrView n = YCbCrView::nv12(nv12.data(), nv12.data() + kPadded * kH, kW, kH, kPadded);
    const YCbCrView u = YCbCrView::yuyv(yuyv.data(), kW, kH, 2 * kPadded);
    for (const int x : {0, 1, 159, 160, 161, 319, 320, 479, 480, 639})
        for (const int y : {0, 1, 2, 239, 479}) {
            const Rgb want = kBands[band_of(x)].rgb;
            for (const Rgb got : {n.rgb_at(x, y), u.rgb_at(x, y)}) {
                EXPECT_NEAR(got.r, want.r, 2) << x << "," << y;
                EXPECT_NEAR(got.g, want.g, 2) << x << "," << y;
                EXPECT_NEAR(got.b, want.b, 2) << x << "," << y;
            }
        }
    // Mono: grey of its luma.
    const std::vector<std::uint8_t> grey(kW * kH, 77);
    const Rgb g = YCbCrView::mono(grey.data(), kW, kH, kW).rgb_at(5, 5);
    EXPECT_EQ((std::vector<int>{g.r, g.g, g.b}), (std::vector<int>{77, 77, 77}));
}

class TempDir {
public:
    TempDir() {
        char tmpl[] = "/tmp/teleaid-scene-XXXXXX";
        dir_ = ::mkdtemp(tmpl);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
    std::string path(const std::string& name) const { return dir_ + "/" + name; }

private:
    std::string dir_;
};

// A 4:2:0 recording of `frames` frames: frame k is the band picture with luma + k.
std::string write_colour_y4m(const TempDir& dir, int frames) {
    const std::string file = dir.path("scene.y4m");
    auto w = Y4mWriter::create(file, kW, kH, 30, 1, Y4mWriter::Chroma::k420jpeg);
    EXPECT_TRUE(w.ok()) << w.message();
    auto planes = make_i420();
    for (int k = 0; k < frames; ++k) {
        for (int i = 0; i < kW * kH; ++i)
            planes[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(kBands[band_of(i % kW)].y - (k % 2));
        EXPECT_TRUE((*w)->write_frame_planes(planes.data(), planes.size()).ok());
    }
    EXPECT_TRUE((*w)->close().ok());
    return file;
}

TEST(SceneColour, AColourY4mSourceKeepsItsChromaInEachFrame) {
    TempDir dir;
    const std::string file = write_colour_y4m(dir, 3);
    FileSourceOptions o;
    o.path = file;
    o.paced = false;
    o.colour = true;
    Y4mSource source(o);
    ASSERT_TRUE(source.start().ok());
    CapturedFrame f;
    for (int k = 0; k < 3; ++k) {
        auto got = source.grab(f, 100);
        ASSERT_TRUE(got.ok()) << got.message();
        ASSERT_EQ(*got, GrabStatus::kFrame);
        ASSERT_FALSE(f.colour.empty());
        ASSERT_FALSE(f.colour.grey());
        EXPECT_EQ(f.colour.y, f.luma.data);
        for (const int x : {10, 200, 400, 600}) {
            const Band& b = kBands[band_of(x)];
            const Rgb got_rgb = f.colour.rgb_at(x, 100);
            const Rgb want = rgb_from_ycbcr(b.y - (k % 2), b.cb, b.cr);
            EXPECT_EQ((std::vector<int>{got_rgb.r, got_rgb.g, got_rgb.b}), (std::vector<int>{want.r, want.g, want.b}));
        }
        source.release(f);
    }
    source.stop();
    // Without colour asked for, the same file gives luma only.
    o.colour = false;
    Y4mSource luma_only(o);
    ASSERT_TRUE(luma_only.start().ok());
    ASSERT_EQ(*luma_only.grab(f, 100), GrabStatus::kFrame);
    EXPECT_TRUE(f.colour.empty());
    luma_only.release(f);
}

// ---------------------------------------------------------------- the scene thread

// A scene camera scripted by the test: `good_frames` frames, then either an error (fail) or a
// grab() that blocks until unblock() (stall), then frames again. Frames come from a FramePool
// whose memory is poisoned (filled) at stop(): a frame read after its pool stopped shows up.
class ScriptedSceneSource final : public Source {
public:
    enum class Then { kFail, kBlock, kFailStart, kFailOnce };
    ScriptedSceneSource(int good_frames, Then then) : good_frames_(good_frames), then_(then) {}
    Result<void> start() override {
        ++starts;
        if (then_ == Then::kFailStart) return make_error("scripted: no such camera");
        std::lock_guard lock(mutex_);
        if (!pool_.configure(4, 64, 48, 2 * Yuv420Image::chroma_size(64, 48)))
            return make_error("scripted: frames still held");
        running_ = true;
        return {};
    }
    void stop() override {
        std::lock_guard lock(mutex_);
        held_at_stop = std::max(held_at_stop, pool_.held_count());
        running_ = false;
        ++stops;
    }
    Result<GrabStatus> grab(CapturedFrame& out, int) override {
        std::this_thread::sleep_for(2ms);
        if (sent_ >= good_frames_ && !resumed_) {
            if (then_ == Then::kFail) return make_error("scripted: camera gone");
            if (then_ == Then::kFailOnce) {
                resumed_ = true;
                return make_error("scripted: camera gone");
            }
            std::unique_lock lock(mutex_);
            blocked_ = true;
            cv_.notify_all();
            cv_.wait(lock, [&] { return unblocked_; });
            resumed_ = true;
        }
        std::lock_guard lock(mutex_);
        if (!running_) return make_error("scripted: grab() while stopped");
        const int slot = pool_.acquire();
        if (slot < 0) return GrabStatus::kStarved;
        Image& img = pool_.image(slot);
        std::fill(img.data(), img.data() + 64 * 48, static_cast<std::uint8_t>(100 + sent_ % 50));
        std::uint8_t* c = pool_.chroma(slot);
        std::fill(c, c + 2 * Yuv420Image::chroma_size(64, 48), std::uint8_t{200});
        out = CapturedFrame{};
        out.luma = img.view();
        out.colour = YCbCrView::i420(img.data(), c, c + Yuv420Image::chroma_size(64, 48), 64, 48, 64, 32);
        out.buffer_index = slot;
        out.sequence = static_cast<std::uint64_t>(sent_++);
        return GrabStatus::kFrame;
    }
    void release(const CapturedFrame& f) override {
        std::lock_guard lock(mutex_);
        EXPECT_TRUE(running_) << "a frame released after its source stopped";
        EXPECT_TRUE(pool_.release(f.buffer_index)) << "released twice";
    }
    int buffer_count() const override { return 4; }
    int width() const override { return 64; }
    int height() const override { return 48; }
    bool live() const override { return true; }
    std::string describe() const override { return "scripted"; }

    void wait_blocked() {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [&] { return blocked_; });
    }
    void unblock() {
        std::lock_guard lock(mutex_);
        unblocked_ = true;
        cv_.notify_all();
    }

    std::atomic<int> starts{0};
    int stops = 0, held_at_stop = -1;

private:
    FramePool pool_;
    std::mutex mutex_;
    std::condition_variable cv_;
    int good_frames_;
    Then then_;
    int sent_ = 0;
    bool blocked_ = false, unblocked_ = false, resumed_ = false, running_ = false;
};

// A wrist camera: a blank picture every 2 ms, live.
class BlankWrist final : public Source {
public:
    Result<void> start() override { return {}; }
    void stop() override {}
    Result<GrabStatus> grab(CapturedFrame& out, int) override {
        std::this_thread::sleep_for(2ms);
        std::lock_guard lock(mutex_);
        for (int i = 0; i < 4; ++i)
            if (!held_[i]) {
                held_[i] = true;
                out = CapturedFrame{};
                out.luma = image_.view();
                out.buffer_index = i;
                out.sequence = sequence_++;
                out.times.capture_ns = monotonic_ns();
                return GrabStatus::kFrame;
            }
        return GrabStatus::kTimeout;
    }
    void release(const CapturedFrame& f) override {
        std::lock_guard lock(mutex_);
        held_[f.buffer_index] = false;
    }
    int buffer_count() const override { return 4; }
    int width() const override { return 640; }
    int height() const override { return 480; }
    bool live() const override { return true; }
    std::string describe() const override { return "blank wrist"; }

private:
    Image image_{640, 480, 128};
    std::mutex mutex_;
    bool held_[4] = {};
    std::uint64_t sequence_ = 0;
};

// The display's use of the scene camera (as app's DisplaySink): per wrist frame, the newest scene
// picture or its sign; records what it saw. Reads the picture's pixels, so ASan sees a stale one.
class SceneWatchingSink final : public FrameSink {
public:
    explicit SceneWatchingSink(SceneCapture& scene) : scene_(scene) {}
    Result<void> consume(CapturedFrame&, const AidFrame&) override {
        const SceneShown s = scene_.newest(monotonic_ns());
        wrist_frames.fetch_add(1);
        if (!s.picture.empty()) {
            pictures.fetch_add(1);
            pixel_sum.fetch_add(s.picture.y[0] + s.picture.cb[0]);
            if (signs_seen.load() > 0) pictures_after_sign.fetch_add(1);
        } else if (std::string(s.sign) == "SCENE CAMERA LOST") {
            signs_seen.fetch_add(1);
        }
        return {};
    }
    std::atomic<int> wrist_frames{0}, pictures{0}, signs_seen{0}, pictures_after_sign{0};
    std::atomic<long> pixel_sum{0};

private:
    SceneCapture& scene_;
};

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds limit = 20s) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (!pred()) {
        if (std::chrono::steady_clock::now() > end) return false;
        std::this_thread::sleep_for(5ms);
    }
    return true;
}

struct WristPipeline {
    Config config = test::config_without_time_budget();
    BlankWrist wrist;
    VisionStage vision{vision_stage_params(config)};
    std::vector<FrameSink*> sinks;
    std::unique_ptr<Pipeline> pipeline;
    explicit WristPipeline(FrameSink* sink) : sinks{sink} {
        pipeline = std::make_unique<Pipeline>(wrist, vision, sinks, config.pipeline, Pipeline::Mode::kLive);
    }
};

TEST(SceneCapture, ASceneCameraThatFailsNeverStopsTheWristPipelineAndIsLoggedOnce) {
    test::LogCapture log;
    auto owned = std::make_unique<ScriptedSceneSource>(20, ScriptedSceneSource::Then::kFail);
    ScriptedSceneSource* source = owned.get();
    SceneCaptureOptions o;
    o.stall_ms = 0;  // only the failure says "lost"
    SceneCapture scene(std::move(owned), o);
    SceneWatchingSink sink(scene);
    WristPipeline wp(&sink);
    scene.start();
    ASSERT_TRUE(wp.pipeline->start().ok());
    ASSERT_TRUE(eventually([&] { return sink.signs_seen.load() > 0; }))
        << "the scene area never said the camera was lost";
    const int at_loss = sink.wrist_frames.load();
    ASSERT_TRUE(eventually([&] { return sink.wrist_frames.load() > at_loss + 50; })) << "the wrist view stopped";
    wp.pipeline->stop();
    scene.stop();
    EXPECT_GT(sink.pictures.load(), 0);
    EXPECT_EQ(sink.pictures_after_sign.load(), 0);
    EXPECT_TRUE(scene.lost());
    EXPECT_EQ(count_of(log.text(), "scene camera scripted: scripted: camera gone"), 1) << log.text();
    EXPECT_EQ(source->stops, 1);
    EXPECT_EQ(source->held_at_stop, 0) << "the source stopped with frames still held";
}

TEST(SceneCapture, AStalledSceneCameraShowsTheSignLogsOnceAndOnceMoreWhenItIsBack) {
    test::LogCapture log;
    auto owned = std::make_unique<ScriptedSceneSource>(10, ScriptedSceneSource::Then::kBlock);
    ScriptedSceneSource* source = owned.get();
    SceneCaptureOptions o;
    o.stall_ms = 100;
    SceneCapture scene(std::move(owned), o);
    SceneWatchingSink sink(scene);
    WristPipeline wp(&sink);
    // Whatever fails below, the scene thread is let out of grab() before anything is joined.
    struct Unblock {
        ScriptedSceneSource* source;
        ~Unblock() { source->unblock(); }
    } unblock_at_exit{source};
    scene.start();
    ASSERT_TRUE(wp.pipeline->start().ok());
    source->wait_blocked();  // the scene thread is stuck inside grab()
    ASSERT_TRUE(eventually([&] { return sink.signs_seen.load() > 0; }));
    const int at_sign = sink.wrist_frames.load();
    ASSERT_TRUE(eventually([&] { return sink.wrist_frames.load() > at_sign + 50; })) << "the wrist view stopped";
    EXPECT_TRUE(scene.lost());
    source->unblock();
    ASSERT_TRUE(eventually([&] { return sink.pictures_after_sign.load() > 0; })) << "the scene never came back";
    ASSERT_TRUE(eventually([&] { return !scene.lost(); }));
    wp.pipeline->stop();
    scene.stop();
    EXPECT_EQ(count_of(log.text(), "no picture for 100 ms"), 1) << log.text();
    EXPECT_EQ(count_of(log.text(), "scene camera scripted: back after"), 1) << log.text();
    EXPECT_EQ(source->held_at_stop, 0);
}

TEST(SceneCapture, ALiveCameraMissingAtStartIsRetriedWithTheBackoffAndSaidOnce) {
    test::LogCapture log;
    auto owned = std::make_unique<ScriptedSceneSource>(0, ScriptedSceneSource::Then::kFailStart);
    ScriptedSceneSource* source = owned.get();
    SceneCaptureOptions o;
    o.stall_ms = 50;
    o.backoff_min_ms = 5;
    o.backoff_max_ms = 20;
    SceneCapture scene(std::move(owned), o);
    scene.start();
    ASSERT_TRUE(eventually([&] { return source->starts.load() >= 4; }));
    // The display meanwhile: first waiting, then lost.
    ASSERT_TRUE(eventually([&] { return std::string(scene.newest(monotonic_ns()).sign) == "SCENE CAMERA LOST"; }));
    scene.stop();
    EXPECT_EQ(count_of(log.text(), "scripted: no such camera (retrying"), 1) << log.text();
    EXPECT_EQ(source->stops, 0) << "a source that never started is not stopped";
}

// A live scene camera that vanishes is reopened by ReopeningSource with the backoff, which
// waits until every frame is back: the display gives its picture back while the sign shows.
// The pictures counted are those after the reopen (a slow machine may show the stall sign
// before the camera fails, which says nothing about the reopen).
TEST(SceneCapture, AVanishedLiveCameraIsReopenedOnceTheDisplayHasGivenItsFrameBack) {
    test::LogCapture log;
    auto owned = std::make_unique<ScriptedSceneSource>(10, ScriptedSceneSource::Then::kFailOnce);
    ScriptedSceneSource* source = owned.get();
    ReopenOptions ro;
    ro.backoff_min_ms = 5;
    ro.backoff_max_ms = 20;
    ro.stall_ms = 0;
    SceneCaptureOptions o;
    o.stall_ms = 100;
    SceneCapture scene(std::make_unique<ReopeningSource>(std::move(owned), ro), o);
    SceneWatchingSink sink(scene);
    WristPipeline wp(&sink);
    scene.start();
    ASSERT_TRUE(wp.pipeline->start().ok());
    ASSERT_TRUE(eventually([&] { return source->starts.load() >= 2; })) << "never reopened";
    const int at_reopen = sink.pictures.load();
    ASSERT_TRUE(eventually([&] { return sink.pictures.load() > at_reopen + 5; })) << "no picture after the reopen";
    EXPECT_GT(sink.signs_seen.load(), 0) << "the scene area never said the camera was lost";
    wp.pipeline->stop();
    scene.stop();
    EXPECT_EQ(source->starts.load(), 2);
    EXPECT_EQ(source->stops, 2);
    EXPECT_EQ(source->held_at_stop, 0);
    EXPECT_EQ(count_of(log.text(), "scene camera scripted: back after"), 1) << log.text();
}

// Pool lifetime: the display holds the newest picture and reads its pixels on every wrist
// frame; when everything stops, every frame goes back before the source stops (its pool would
// be freed there), on the normal path and after the scene camera failed.
TEST(SceneCapture, NoFrameOutlivesItsPoolWhenTheSessionStops) {
    for (const bool fail : {false, true}) {
        SCOPED_TRACE(fail ? "after a failure" : "running");
        auto owned = std::make_unique<ScriptedSceneSource>(fail ? 6 : 1000000, ScriptedSceneSource::Then::kFail);
        ScriptedSceneSource* source = owned.get();
        SceneCapture scene(std::move(owned), SceneCaptureOptions{});
        SceneWatchingSink sink(scene);
        WristPipeline wp(&sink);
        scene.start();
        ASSERT_TRUE(wp.pipeline->start().ok());
        ASSERT_TRUE(eventually([&] { return fail ? sink.signs_seen.load() > 0 : sink.pictures.load() > 5; }));
        wp.pipeline->stop();
        scene.stop();
        EXPECT_EQ(source->stops, 1);
        EXPECT_EQ(source->held_at_stop, 0);
        if (!fail) {
            EXPECT_GT(sink.pixel_sum.load(), 0);
        }
    }
}

// A colour Y4M as the scene camera, to its end: its last picture stays (no sign), and the real
// source's pool outlives every frame (ASan).
TEST(SceneCapture, AColourRecordingPlaysToItsEndAndItsLastPictureStays) {
    TempDir dir;
    const std::string file = write_colour_y4m(dir, 5);
    FileSourceOptions fo;
    fo.path = file;
    fo.paced = true;
    fo.fps = 200;
    fo.colour = true;
    SceneCaptureOptions o;
    o.stall_ms = 50;
    SceneCapture scene(std::make_unique<Y4mSource>(fo), o);
    scene.start();
    // The display takes each picture (handing the last one back), as it does per wrist frame.
    ASSERT_TRUE(eventually([&] {
        (void)scene.newest(monotonic_ns());
        return scene.frames() == 5;
    }));
    std::this_thread::sleep_for(100ms);  // longer than stall_ms: an ended file is not a lost camera
    const SceneShown s = scene.newest(monotonic_ns());
    ASSERT_FALSE(s.picture.empty());
    EXPECT_FALSE(scene.lost());
    const Rgb c = s.picture.rgb_at(10, 10);
    const Rgb want = rgb_from_ycbcr(kBands[0].y - 0, kBands[0].cb, kBands[0].cr);  // frame 4: luma + 0
    EXPECT_EQ((std::vector<int>{c.r, c.g, c.b}), (std::vector<int>{want.r, want.g, want.b}));
    scene.stop();
}

// ---------------------------------------------------------------- the synthetic scene camera

TEST(SyntheticScene, SeesTheCardWhereItStandsAndTheToolWhereTheWristCameraIs) {
    const Config config = default_config();
    SceneViewOptions v;
    SceneViewRenderer r(config.target, v, Trajectory::home_pose());
    Yuv420Image image(v.width, v.height);
    std::uint8_t* cb = image.chroma();
    std::uint8_t* cr = cb + Yuv420Image::chroma_size(v.width, v.height);
    // The tool far out of the way (behind the scene camera): the card alone.
    Transform away = Transform::Identity();
    away.translation() = Eigen::Vector3d(0, 0, -1e5);
    r.render(away, image.luma().data, cb, cr);
    const YCbCrView view = image.view();
    // The camera stands ~1.2 m behind, ~1.1 m right: the card is in the picture, smaller than it.
    Eigen::Vector3d card_centre = Eigen::Vector3d::Zero();
    for (const auto& p : config.target.points_mm) card_centre += p / kTargetPoints;
    const Eigen::Vector3d home = Trajectory::home_pose().inverse().translation();
    Eigen::Vector2d aim, centre, p1;
    ASSERT_TRUE(r.project(0.5 * (card_centre + home), aim));  // aimed half-way to the tool's home
    EXPECT_NEAR(aim.x(), v.aim_x * v.width, 1e-6);
    EXPECT_NEAR(aim.y(), v.aim_y * v.height, 1e-6);
    ASSERT_TRUE(r.project(card_centre, centre));
    // Left of and below the middle: clear of the wrist view's quadrant (upper right).
    EXPECT_LT(centre.x(), v.width / 2.0);
    EXPECT_GT(centre.y(), v.height / 2.0);
    const Eigen::Vector3d eye = r.T_scene_target().inverse().translation();
    EXPECT_GT(eye.norm(), 1500.0);
    EXPECT_LT(eye.norm(), 1800.0);
    // A CCC's ring is black, its centre and the card white.
    const Eigen::Vector3d& P1 = config.target.points_mm[0];
    const double ring_r = (config.target.ring_outer_diameter_mm + config.target.ring_inner_diameter_mm) / 4;
    ASSERT_TRUE(r.project(P1 + Eigen::Vector3d(ring_r, 0, 0), p1));
    EXPECT_LT(view.y[static_cast<int>(p1.y()) * view.y_stride + static_cast<int>(p1.x())], 60);
    ASSERT_TRUE(r.project(P1, p1));
    const int card_x = static_cast<int>((centre.x() + p1.x()) / 2),
              card_y = static_cast<int>((centre.y() + p1.y()) / 2);
    EXPECT_GT(view.y[card_y * view.y_stride + card_x], 200);
    // In colour: the wall and table are not grey.
    EXPECT_NE(view.rgb_at(5, 5).b, view.rgb_at(5, 5).r);
    EXPECT_NE(view.cr[(v.height / 2 - 2) * view.c_stride + 2], 128);

    // The tool at the home pose: drawn around where the wrist camera is, the arm orange.
    std::vector<std::uint8_t> alone(view.y, view.y + v.width * v.height);
    r.render(Trajectory::home_pose(), image.luma().data, cb, cr);
    Eigen::Vector2d tool;
    ASSERT_TRUE(r.project(Trajectory::home_pose().inverse().translation(), tool));
    int changed = 0, orange = 0, x0 = v.width, x1 = -1, y0 = v.height, y1 = -1;
    for (int y = 0; y < v.height; ++y)
        for (int x = 0; x < v.width; ++x) {
            if (view.y[y * view.y_stride + x] == alone[static_cast<std::size_t>(y * v.width + x)]) continue;
            ++changed;
            x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
            const Rgb c = view.rgb_at(x, y);
            orange += c.r > 2 * c.b + 40 && c.r > c.g + 30;
        }
    EXPECT_GT(changed, 2000) << "the tool covers a good part of the picture";
    EXPECT_GT(orange, 500) << "the arm is orange";
    EXPECT_TRUE(tool.x() >= x0 && tool.x() <= x1 && tool.y() >= y0 && tool.y() <= y1)
        << "the wrist camera at " << tool.transpose() << " is inside the tool's pixels [" << x0 << ", " << x1 << "] x ["
        << y0 << ", " << y1 << "]";
}

TEST(SyntheticScene, TheSourceGivesColourFramesThatFollowTheTrajectory) {
    const Config config = default_config();
    SyntheticSceneSourceOptions o;
    o.paced = false;
    o.fps = 30;
    o.trajectory = TrajectoryKind::approach;
    SyntheticSceneSource s(config.camera, config.target, o);
    ASSERT_TRUE(s.start().ok());
    CapturedFrame a, b;
    ASSERT_EQ(*s.grab(a, 100), GrabStatus::kFrame);
    for (int k = 0; k < 119; ++k) {
        ASSERT_EQ(*s.grab(b, 100), GrabStatus::kFrame);
        s.release(b);
    }
    ASSERT_EQ(*s.grab(b, 100), GrabStatus::kFrame);
    ASSERT_FALSE(a.colour.grey());
    EXPECT_EQ(a.colour.width, 640);
    int differ = 0;
    for (int i = 0; i < 640 * 480; ++i) differ += a.luma.data[i] != b.luma.data[i];
    EXPECT_GT(differ, 500) << "the tool moved between frame 0 and frame 120 (4 s: at the goal)";
    s.release(a);
    s.release(b);
    s.stop();
}

}  // namespace
}  // namespace teleaid
