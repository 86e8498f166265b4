// The Prometheus text file of [service] metrics_file (service/metrics.hpp) and where the
// service's files go by default (service/unit_directories.hpp).
#include <gtest/gtest.h>

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "support/prometheus_text.hpp"
#include "teleaid/image/atomic_file.hpp"
#include "teleaid/service/metrics.hpp"
#include "teleaid/service/unit_directories.hpp"

namespace teleaid {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(FrameMeter, CountsFoundDegradedAndLossesButNotASwitchedOffTracker) {
    FrameMeter meter;
    meter.record(true, false, true, 2 * kMs);
    meter.record(true, true, true, 2 * kMs);
    meter.record(false, false, true, 2 * kMs);  // lost
    meter.record(false, false, true, 2 * kMs);  // still lost: no second loss
    meter.record(true, false, true, 2 * kMs);
    meter.record(false, false, false, 2 * kMs);  // tracking switched off: no loss
    meter.record(true, false, true, -1);         // no capture time: not in the latency histogram
    const FrameMeter::Counts c = meter.counts();
    EXPECT_EQ(c.found, 4u);
    EXPECT_EQ(c.degraded, 1u);
    EXPECT_EQ(c.losses, 1u);
    EXPECT_EQ(c.latency_count, 6u);
    EXPECT_EQ(c.latency_sum_ns, static_cast<std::uint64_t>(12 * kMs));
}

TEST(FrameMeter, QuantilesInterpolateInsideTheirBucketOverTheInterval) {
    FrameMeter meter;
    const FrameMeter::Counts empty = meter.counts();
    EXPECT_TRUE(std::isnan(latency_quantile_s(empty, empty, 0.5))) << "no frames, no quantile";
    // 98 frames in (2, 3] ms, 2 in (50, 75] ms.
    for (int i = 0; i < 98; ++i) meter.record(true, false, true, 2 * kMs + kMs / 2);
    for (int i = 0; i < 2; ++i) meter.record(true, false, true, 60 * kMs);
    const FrameMeter::Counts first = meter.counts();
    const double p50 = latency_quantile_s(empty, first, 0.5);
    EXPECT_GT(p50, 0.002);
    EXPECT_LE(p50, 0.003);
    const double p99 = latency_quantile_s(empty, first, 0.99);
    EXPECT_GT(p99, 0.05);
    EXPECT_LE(p99, 0.075);
    // The next interval sees only its own frames.
    for (int i = 0; i < 10; ++i) meter.record(true, false, true, 400 * kMs);
    const FrameMeter::Counts second = meter.counts();
    const double later = latency_quantile_s(first, second, 0.5);
    EXPECT_GT(later, 0.25);
    EXPECT_LE(later, 0.5);
    // Above the last bound: the last bound, as Prometheus answers.
    meter.record(true, false, true, 5000 * kMs);
    EXPECT_EQ(latency_quantile_s(second, meter.counts(), 0.5), FrameMeter::kBucketUpperS.back());
}

TEST(PrometheusFile, IsValidTextFormatWithEveryCounterAndAnAtomicReadableFile) {
    FrameMeter meter;
    for (int i = 0; i < 30; ++i) meter.record(i % 10 != 9, i == 3, true, (1 + i % 4) * kMs);
    ServiceCounters c;
    c.captured = 31;
    c.processed = 30;
    c.shown = 30;
    c.dropped_vision = 1;
    c.camera_reopens = 2;
    c.reloads = 1;
    c.source_errors = 3;
    c.frames = meter.counts();
    c.latency_p50_s = 0.0025;
    c.latency_p99_s = std::nan("");
    c.fps = 29.5;
    c.state = TrackerState::kTrack;
    c.found = true;
    c.running = true;
    const test::PrometheusText p = test::parse_prometheus_text(prometheus_text(c));
    ASSERT_EQ(p.error, "") << prometheus_text(c);
    EXPECT_EQ(p.at("teleaid_up"), 1.0);
    EXPECT_EQ(p.at("teleaid_frames_total{stage=\"captured\"}"), 31.0);
    EXPECT_EQ(p.at("teleaid_frames_total{stage=\"shown\"}"), 30.0);
    EXPECT_EQ(p.at("teleaid_frames_dropped_total{cause=\"vision\"}"), 1.0);
    EXPECT_EQ(p.at("teleaid_frames_found_total"), 27.0);
    EXPECT_EQ(p.at("teleaid_frames_degraded_total"), 1.0);
    EXPECT_EQ(p.at("teleaid_target_losses_total"), 3.0);
    EXPECT_EQ(p.at("teleaid_camera_reopens_total"), 2.0);
    EXPECT_EQ(p.at("teleaid_camera_errors_total"), 3.0);
    EXPECT_EQ(p.at("teleaid_reloads_total"), 1.0);
    EXPECT_EQ(p.at("teleaid_tracker_state{state=\"track\"}"), 1.0);
    EXPECT_EQ(p.at("teleaid_tracker_state{state=\"acquire\"}"), 0.0);
    EXPECT_EQ(p.at("teleaid_target_found"), 1.0);
    EXPECT_EQ(p.at("teleaid_fps"), 29.5);
    EXPECT_EQ(p.at("teleaid_latency_window_seconds{quantile=\"0.5\"}"), 0.0025);
    EXPECT_TRUE(std::isnan(p.at("teleaid_latency_window_seconds{quantile=\"0.99\"}")));
    EXPECT_EQ(p.types.at("teleaid_latency_seconds"), "histogram");
    // The histogram: cumulative buckets, +Inf equal to the count, the sum of the latencies.
    double previous = 0.0;
    for (double le : FrameMeter::kBucketUpperS) {
        const std::string key = "teleaid_latency_seconds_bucket{le=\"" + prometheus_number(le) + "\"}";
        ASSERT_FALSE(std::isnan(p.at(key))) << key;
        EXPECT_GE(p.at(key), previous) << key;
        previous = p.at(key);
    }
    EXPECT_EQ(p.at("teleaid_latency_seconds_bucket{le=\"0.001\"}"), 8.0) << "the 1 ms frames";
    EXPECT_EQ(p.at("teleaid_latency_seconds_bucket{le=\"0.0005\"}"), 0.0) << "bounds written as short as they read";
    EXPECT_EQ(p.at("teleaid_latency_seconds_bucket{le=\"+Inf\"}"), 30.0);
    EXPECT_EQ(p.at("teleaid_latency_seconds_count"), 30.0);
    EXPECT_NEAR(p.at("teleaid_latency_seconds_sum"), (8 * 1 + 8 * 2 + 7 * 3 + 7 * 4) * 1e-3, 1e-12);

    // On disk: atomically, and readable by node-exporter's user whatever the writer's umask.
    const std::string dir = ::testing::TempDir() + "teleaid_metrics_" + std::to_string(::getpid());
    std::filesystem::create_directories(dir);
    const mode_t old_mask = ::umask(077);
    const Result<void> w = write_prometheus_file(dir + "/teleaid.prom", c);
    ::umask(old_mask);
    ASSERT_TRUE(w.ok()) << w.message();
    struct stat st {};
    ASSERT_EQ(::stat((dir + "/teleaid.prom").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0644u);
    auto text = read_whole_file(dir + "/teleaid.prom");
    ASSERT_TRUE(text.ok());
    EXPECT_EQ(*text, prometheus_text(c));
    EXPECT_FALSE(std::filesystem::exists(dir + "/.teleaid.prom.tmp"));
    std::filesystem::remove_all(dir);
}

// The scene camera's families are there only where one ran, with its totals and its sign.
TEST(PrometheusFile, TheSceneCamerasFamiliesAreWrittenOnlyWhereOneRan) {
    ServiceCounters c;
    c.running = true;
    const test::PrometheusText without = test::parse_prometheus_text(prometheus_text(c));
    ASSERT_EQ(without.error, "");
    EXPECT_EQ(without.types.count("teleaid_scene_frames_total"), 0u);
    EXPECT_EQ(without.types.count("teleaid_scene_camera_lost"), 0u);
    c.scene_camera = true;
    c.scene_frames = 41;
    c.scene_reopens = 2;
    c.scene_lost = true;
    const test::PrometheusText with = test::parse_prometheus_text(prometheus_text(c));
    ASSERT_EQ(with.error, "") << prometheus_text(c);
    EXPECT_EQ(with.at("teleaid_scene_frames_total"), 41.0);
    EXPECT_EQ(with.at("teleaid_scene_camera_reopens_total"), 2.0);
    EXPECT_EQ(with.at("teleaid_scene_camera_lost"), 1.0);
    EXPECT_EQ(with.types.at("teleaid_scene_camera_lost"), "gauge");
}

// The reader the file is checked with must itself refuse what node-exporter refuses.
TEST(PrometheusTextReader, RefusesMalformedText) {
    const std::string ok = "# HELP a_total A.\n# TYPE a_total counter\na_total{x=\"1\",y=\"two\"} 3\n";
    EXPECT_EQ(test::parse_prometheus_text(ok).error, "");
    EXPECT_EQ(test::parse_prometheus_text(ok).at("a_total{x=\"1\",y=\"two\"}"), 3.0);
    const std::string bad[] = {
        "a_total 3\n",                                     // no TYPE
        "# TYPE a counter\na 3",                           // no final newline
        "# TYPE a counter\na{x=1} 3\n",                    // unquoted label value
        "# TYPE a counter\na{x=\"1\"} 3\na{x=\"1\"} 4\n",  // the same sample twice
        "# TYPE a counter\na -1\n",                        // a counter below 0
        "# TYPE a gauge\na three\n",                       // not a number
        "# TYPE a gauge\na 1\n# HELP a late\n",            // HELP after the samples
        "# TYPE 1a gauge\n",                               // not a name
        "# TYPE a gauge\na  1\n",                          // two spaces
    };
    for (const std::string& text : bad) EXPECT_NE(test::parse_prometheus_text(text).error, "") << text;
}

TEST(UnitDirectories, SnapshotsFollowTheUnitsStateThenRuntimeDirectory) {
    ServiceParams p;
    ::unsetenv("STATE_DIRECTORY");
    ::unsetenv("RUNTIME_DIRECTORY");
    EXPECT_EQ(snapshot_file(p), "/tmp/teleaid-snapshot.png") << "outside a unit";
    ::setenv("RUNTIME_DIRECTORY", "/run/teleaid", 1);
    EXPECT_EQ(snapshot_file(p), "/run/teleaid/snapshot.png");
    ::setenv("STATE_DIRECTORY", "/var/lib/teleaid/:/var/lib/other", 1);
    EXPECT_EQ(unit_directory("STATE_DIRECTORY"), "/var/lib/teleaid") << "the first of the list, no trailing slash";
    EXPECT_EQ(snapshot_file(p), "/var/lib/teleaid/snapshot.png");
    p.snapshot_file = "/srv/shots/panel.png";
    EXPECT_EQ(snapshot_file(p), "/srv/shots/panel.png") << "the config's key wins";
    ::unsetenv("STATE_DIRECTORY");
    ::unsetenv("RUNTIME_DIRECTORY");
}

}  // namespace
}  // namespace teleaid
