// `teleaid bench` end to end on a few synthetic frames: its last line of stdout is the JSON
// summary with the keys the issue fixes and values that hang together. No timing assertions
// (speed is measured by the harness itself, not checked here).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef TELEAID_BINARY
#error "TELEAID_BINARY must be defined to the path of the teleaid executable"
#endif

namespace {

struct BenchRun {
    int status = -1;
    std::string out, err;
};

class BenchCli : public ::testing::Test {
protected:
    void SetUp() override {
        char tmpl[] = "/tmp/teleaid_bench_test_XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override {
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
    BenchRun bench(const std::string& args) {
        BenchRun r;
        const std::string err_path = dir_ + "/stderr.txt";
        const std::string cmd = std::string(TELEAID_BINARY) + " bench " + args + " 2>" + err_path;
        std::FILE* p = ::popen(cmd.c_str(), "r");
        if (!p) return r;
        char buf[4096];
        std::size_t n = 0;
        while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
        const int status = ::pclose(p);
        r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        std::ifstream in(err_path);
        r.err.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        return r;
    }
    std::string dir_;
};

std::string last_line(const std::string& text) {
    std::string s = text;
    while (!s.empty() && s.back() == '\n') s.pop_back();
    const std::size_t nl = s.rfind('\n');
    return nl == std::string::npos ? s : s.substr(nl + 1);
}

// The number after "key": inside `object` (the first occurrence), NaN if absent or null.
double number_after(const std::string& object, const std::string& key) {
    const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+)");
    std::smatch m;
    if (!std::regex_search(object, m, re)) return NAN;
    return std::stod(m[1].str());
}

// The {...} that follows "key": (no nested objects inside a summary).
std::string object_after(const std::string& json, const std::string& key) {
    const std::size_t at = json.find("\"" + key + "\": {");
    if (at == std::string::npos) return "";
    const std::size_t open = json.find('{', at), close = json.find('}', open);
    return json.substr(open, close - open + 1);
}

void expect_sane_summary(const std::string& summary, const std::string& what) {
    SCOPED_TRACE(what);
    const std::string s = object_after(summary, what);
    ASSERT_FALSE(s.empty()) << "no \"" << what << "\" in " << summary;
    const double p50 = number_after(s, "p50"), p90 = number_after(s, "p90"), p99 = number_after(s, "p99"),
                 p999 = number_after(s, "p999"), max = number_after(s, "max");
    ASSERT_TRUE(std::isfinite(p50) && std::isfinite(p99) && std::isfinite(max)) << s;
    EXPECT_GE(p50, 0.0);
    EXPECT_LE(p50, p90);
    EXPECT_LE(p90, p99);
    EXPECT_LE(p99, p999);
    EXPECT_LE(p999, max);
}

TEST_F(BenchCli, PrintsTheSummaryAsTheLastLineWithSaneValues) {
    const std::string csv = dir_ + "/frames.csv", png = dir_ + "/plot.png";
    const BenchRun r = bench("--frames 24 --prerender 3 --warmup 2 --fps 60 --no-compare --fb " + dir_ +
                             "/fb.raw --csv " + csv + " --plot " + png);
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string json = last_line(r.out);
    ASSERT_FALSE(json.empty());
    EXPECT_EQ(json.front(), '{');
    EXPECT_EQ(json.back(), '}');
    for (const char* key :
         {"\"e2e_us\"", "\"stages\"", "\"frames\"", "\"dropped\"", "\"fps\"", "\"dropped_by\"", "\"cpu_us_per_frame\""})
        EXPECT_NE(json.find(key), std::string::npos) << key << " missing in " << json;
    expect_sane_summary(json, "e2e_us");
    for (const char* stage : {"threshold", "components", "ccc", "target", "pose", "vision", "queue", "compose"})
        expect_sane_summary(json, stage);
    const double frames = number_after(json, "frames"), dropped = number_after(json, "dropped");
    const double captured = number_after(json, "captured");
    EXPECT_GT(frames, 0.0);
    EXPECT_LE(frames, 24.0);
    EXPECT_GE(dropped, 0.0);
    EXPECT_EQ(frames + dropped, captured + number_after(object_after(json, "dropped_by"), "source"))
        << "every frame is either shown or dropped: " << json;
    // End to end includes vision and compose: its median cannot be below theirs.
    EXPECT_GE(number_after(object_after(json, "e2e_us"), "max"), number_after(object_after(json, "vision"), "p50"));
    EXPECT_GT(number_after(json, "cpu_us_per_frame"), 0.0);

    // One CSV row per frame shown, plus the header; and a PNG.
    std::ifstream in(csv);
    std::string line;
    int rows = 0;
    while (std::getline(in, line)) ++rows;
    EXPECT_EQ(rows, static_cast<int>(frames) + 1);
    std::ifstream png_in(png, std::ios::binary);
    char magic[8] = {};
    png_in.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

TEST_F(BenchCli, AcquireModeSearchesTheWholeImageOnEveryFrame) {
    const BenchRun r = bench("--mode acquire --frames 12 --prerender 2 --warmup 0 --fps 0 --no-compare --no-display");
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string json = last_line(r.out);
    EXPECT_EQ(number_after(object_after(json, "states"), "track"), 0.0) << json;
    EXPECT_EQ(number_after(object_after(json, "states"), "acquire"), number_after(json, "frames")) << json;
    EXPECT_NE(json.find("\"compose\": {\"p50\": null"), std::string::npos) << "no display, no compose: " << json;
}

TEST_F(BenchCli, RefusesBadArguments) {
    EXPECT_EQ(bench("--mode sideways").status, 2);
    EXPECT_EQ(bench("--size 640").status, 2);
    EXPECT_EQ(bench("--ring-size-px 5 --depth-mm 300").status, 2);
    EXPECT_EQ(bench("--ring-size-px 500").status, 2);
    EXPECT_EQ(bench("--depth-mm 100").status, 2) << "rings off the synthetic card";
}

}  // namespace
