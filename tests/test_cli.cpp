// The teleaid command line, end to end: runs the real executable (TELEAID_BINARY) with its
// stdout and stderr captured, on files written under a fresh mkdtemp directory.
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef TELEAID_BINARY
#error "TELEAID_BINARY must be defined to the path of the teleaid executable"
#endif
#ifndef TELEAID_SOURCE_DIR
#error "TELEAID_SOURCE_DIR must be defined"
#endif

namespace {

// ---------------------------------------------------------------- running the program

struct ProcResult {
    int status = -1;  // exit status; 128 + signal if killed; -1 if it could not run or timed out
    bool timed_out = false;
    std::string out, err;
};

std::ostream& operator<<(std::ostream& os, const ProcResult& r) {
    return os << "exit " << r.status << (r.timed_out ? " (timed out)" : "") << "\n--- stdout:\n"
              << r.out << "\n--- stderr:\n"
              << r.err;
}

// Runs TELEAID_BINARY with `args`, capturing both streams (read concurrently, so a chatty
// child cannot dead-lock on a full pipe). A child still running after `timeout` is killed.
ProcResult run_teleaid(const std::vector<std::string>& args, std::chrono::seconds timeout = std::chrono::seconds(120)) {
    ProcResult r;
    int out_pipe[2], err_pipe[2];
    if (::pipe2(out_pipe, O_CLOEXEC) != 0) return r;
    if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
        ::close(out_pipe[0]);
        ::close(out_pipe[1]);
        return r;
    }
    std::vector<std::string> storage;
    storage.emplace_back(TELEAID_BINARY);
    storage.insert(storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : storage) argv.push_back(s.data());
    argv.push_back(nullptr);

    const pid_t pid = ::fork();
    if (pid < 0) {
        for (int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]}) ::close(fd);
        return r;
    }
    if (pid == 0) {
        ::dup2(out_pipe[1], STDOUT_FILENO);
        ::dup2(err_pipe[1], STDERR_FILENO);
        const int devnull = ::open("/dev/null", O_RDONLY);
        if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
        ::execv(argv[0], argv.data());
        const char msg[] = "exec failed\n";
        (void)!::write(STDERR_FILENO, msg, sizeof msg - 1);
        ::_exit(127);
    }
    ::close(out_pipe[1]);
    ::close(err_pipe[1]);
    pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
    std::string* sinks[2] = {&r.out, &r.err};
    int open_fds = 2;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (open_fds > 0) {
        if (std::chrono::steady_clock::now() > deadline) {
            ::kill(pid, SIGKILL);
            r.timed_out = true;
            break;
        }
        const int n = ::poll(fds, 2, 500);
        if (n < 0 && errno != EINTR) break;
        for (int i = 0; i < 2; ++i) {
            if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            char buf[4096];
            const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
            if (got > 0) {
                sinks[i]->append(buf, static_cast<std::size_t>(got));
            } else if (got == 0 || errno != EINTR) {
                ::close(fds[i].fd);
                fds[i].fd = -1;
                --open_fds;
            }
        }
    }
    for (auto& f : fds)
        if (f.fd >= 0) ::close(f.fd);
    int wstatus = 0;
    while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {}
    if (r.timed_out) {
        r.status = -1;
    } else if (WIFEXITED(wstatus)) {
        r.status = WEXITSTATUS(wstatus);
    } else if (WIFSIGNALED(wstatus)) {
        r.status = 128 + WTERMSIG(wstatus);
    }
    return r;
}

// ---------------------------------------------------------------- files

std::string config_path() { return std::string(TELEAID_SOURCE_DIR) + "/firmware-config/teleaid.toml"; }

void write_file(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    ASSERT_TRUE(f.good()) << "cannot write " << path;
}

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool contains(const std::string& haystack, const std::string& needle) {
    return haystack.find(needle) != std::string::npos;
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
}

// ---------------------------------------------------------------- a tiny JSON reader

// Skips a JSON value starting at `i` (string, array, object or scalar); returns the index
// just past it, or npos if the string or bracket is never closed.
std::size_t skip_value(const std::string& s, std::size_t i) {
    if (i >= s.size()) return i;
    if (s[i] == '"') {
        for (++i; i < s.size(); ++i) {
            if (s[i] == '\\') {
                ++i;
            } else if (s[i] == '"') {
                return i + 1;
            }
        }
        return std::string::npos;
    }
    if (s[i] == '[' || s[i] == '{') {
        int depth = 0;
        for (; i < s.size(); ++i) {
            const char c = s[i];
            if (c == '"') {
                const std::size_t end = skip_value(s, i);
                if (end == std::string::npos) return end;
                i = end - 1;
            } else if (c == '[' || c == '{') {
                ++depth;
            } else if (c == ']' || c == '}') {
                if (--depth == 0) return i + 1;
            }
        }
        return std::string::npos;
    }
    while (i < s.size() && s[i] != ',' && s[i] != '}' && s[i] != ']') ++i;
    return i;
}

// The raw text of the value of top-level member `key` of the object `obj`, or "" if absent.
// Only top-level members count (nested objects are skipped as values).
std::string raw_member(const std::string& obj, const std::string& key) {
    std::size_t i = obj.find('{');
    if (i == std::string::npos) return "";
    ++i;
    while (i < obj.size()) {
        while (i < obj.size() && (obj[i] == ' ' || obj[i] == ',' || obj[i] == '\n' || obj[i] == '\t')) ++i;
        if (i >= obj.size() || obj[i] != '"') return "";
        const std::size_t kend = skip_value(obj, i);
        if (kend == std::string::npos) return "";
        const std::string k = obj.substr(i + 1, kend - i - 2);
        i = kend;
        while (i < obj.size() && (obj[i] == ' ' || obj[i] == ':')) ++i;
        const std::size_t vend = skip_value(obj, i);
        if (vend == std::string::npos) return "";
        if (k == key) {
            std::string v = obj.substr(i, vend - i);
            while (!v.empty() && v.back() == ' ') v.pop_back();
            return v;
        }
        i = vend;
    }
    return "";
}

bool has_member(const std::string& obj, const std::string& key) { return !raw_member(obj, key).empty(); }

// A JSON string value, unescaped (the escapes teleaid writes).
std::string string_member(const std::string& obj, const std::string& key) {
    const std::string raw = raw_member(obj, key);
    if (raw.size() < 2 || raw.front() != '"' || raw.back() != '"') return "<not a string: " + raw + ">";
    std::string out;
    for (std::size_t i = 1; i + 1 < raw.size(); ++i) {
        if (raw[i] == '\\' && i + 2 < raw.size()) {
            const char e = raw[++i];
            out += e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e;
        } else {
            out += raw[i];
        }
    }
    return out;
}

// Every number in `raw`, in order (nesting ignored).
std::vector<double> numbers_in(const std::string& raw) {
    std::vector<double> out;
    const char* p = raw.c_str();
    while (*p) {
        if ((*p >= '0' && *p <= '9') || (*p == '-' && p[1] >= '0' && p[1] <= '9')) {
            char* end = nullptr;
            out.push_back(std::strtod(p, &end));
            p = end;
        } else {
            ++p;
        }
    }
    return out;
}

double number_member(const std::string& obj, const std::string& key) {
    const std::vector<double> v = numbers_in(raw_member(obj, key));
    return v.size() == 1 ? v[0] : NAN;
}

// A JSON array of arrays of numbers, e.g. [[1, 2], [3, 4]]; empty if it is not one.
std::vector<std::vector<double>> matrix_member(const std::string& obj, const std::string& key) {
    const std::string raw = raw_member(obj, key);
    std::vector<std::vector<double>> rows;
    if (raw.empty() || raw.front() != '[') return rows;
    int depth = 0;
    std::string row;
    for (char c : raw) {
        if (c == '[') {
            if (++depth == 2) row.clear();
        } else if (c == ']') {
            if (depth-- == 2) rows.push_back(numbers_in(row));
        } else if (depth == 2) {
            row += c;
        } else if (depth == 1 && c != ',' && c != ' ') {
            return {};  // a scalar at the outer level: not an array of arrays
        }
    }
    return rows;
}

// One complete JSON object on the line: braces balanced, nothing after the closing brace.
bool is_json_object(const std::string& line) {
    if (line.empty() || line.front() != '{') return false;
    return skip_value(line, 0) == line.size();
}

// ---------------------------------------------------------------- fixture

class Cli : public ::testing::Test {
protected:
    void SetUp() override {
        char templ[] = "/tmp/teleaid_cli_XXXXXX";
        ASSERT_NE(::mkdtemp(templ), nullptr) << std::strerror(errno);
        dir_ = templ;
    }
    void TearDown() override {
        if (!dir_.empty()) {
            std::error_code ec;
            std::filesystem::remove_all(dir_, ec);
        }
    }
    std::string path(const std::string& name) const { return dir_ + "/" + name; }

    // Renders the target at `pose` into DIR/name (and its truth DIR/name-without-.pgm.json).
    void render(const std::string& name, const std::string& pose, std::vector<std::string> extra = {}) {
        std::vector<std::string> args = {"render",  "--config", config_path(), "--pose",  pose,
                                         "--noise", "1",        "--out",       path(name)};
        args.insert(args.end(), extra.begin(), extra.end());
        const ProcResult r = run_teleaid(args);
        ASSERT_EQ(r.status, 0) << r;
    }
    std::string truth_of(const std::string& name) const {
        std::string base = name.substr(0, name.size() - 4);
        return lines_of(read_file(path(base + ".json"))).at(0);
    }

    // Checks a detection line against its render truth: points within 0.2 px, translation
    // within 2 mm.
    static void expect_matches_truth(const std::string& det, const std::string& truth) {
        const auto pts = matrix_member(det, "points_px"), truth_pts = matrix_member(truth, "points_px");
        ASSERT_EQ(pts.size(), 5u) << det;
        ASSERT_EQ(truth_pts.size(), 5u) << truth;
        for (int k = 0; k < 5; ++k) {
            ASSERT_EQ(pts[k].size(), 2u) << det;
            ASSERT_EQ(truth_pts[k].size(), 2u) << truth;
            const double e = std::hypot(pts[k][0] - truth_pts[k][0], pts[k][1] - truth_pts[k][1]);
            EXPECT_LT(e, 0.2) << "point P" << k + 1 << ": (" << pts[k][0] << ", " << pts[k][1] << ") vs truth ("
                              << truth_pts[k][0] << ", " << truth_pts[k][1] << ")";
        }
        const auto T = matrix_member(det, "T_camera_target"), Tt = matrix_member(truth, "T_camera_target");
        ASSERT_EQ(T.size(), 4u) << det;
        ASSERT_EQ(Tt.size(), 4u) << truth;
        for (int r = 0; r < 4; ++r) {
            ASSERT_EQ(T[r].size(), 4u) << det;
            ASSERT_EQ(Tt[r].size(), 4u) << truth;
        }
        const double dt = std::sqrt(std::pow(T[0][3] - Tt[0][3], 2) + std::pow(T[1][3] - Tt[1][3], 2) +
                                    std::pow(T[2][3] - Tt[2][3], 2));
        EXPECT_LT(dt, 2.0) << "translation (" << T[0][3] << ", " << T[1][3] << ", " << T[2][3] << ") vs truth ("
                           << Tt[0][3] << ", " << Tt[1][3] << ", " << Tt[2][3] << ")";
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(T[r][c], Tt[r][c], 0.01) << "R(" << r << "," << c << ")";
        EXPECT_EQ(T[3], (std::vector<double>{0, 0, 0, 1}));
    }

    std::string dir_;
};

// ---------------------------------------------------------------- the JSON reader itself

TEST(CliJsonReader, ReadsMembersOfTeleaidShapedLines) {
    const std::string line =
        R"({"image": "a \"b\".pgm", "found": true, "points_px": [[1.5, -2], [3e2, 4]], "n": {"found": false}, "x": -0.25})";
    EXPECT_TRUE(is_json_object(line));
    EXPECT_FALSE(is_json_object(line.substr(0, line.size() - 1)));
    EXPECT_EQ(string_member(line, "image"), "a \"b\".pgm");
    EXPECT_EQ(raw_member(line, "found"), "true");
    EXPECT_EQ(matrix_member(line, "points_px"), (std::vector<std::vector<double>>{{1.5, -2}, {300, 4}}));
    EXPECT_DOUBLE_EQ(number_member(line, "x"), -0.25);
    EXPECT_FALSE(has_member(line, "missing"));
}

// ---------------------------------------------------------------- usage

TEST_F(Cli, NoArgumentsExits2WithUsageOnStderr) {
    const ProcResult r = run_teleaid({});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(contains(r.err, "usage: teleaid")) << r;
    EXPECT_TRUE(r.out.empty()) << r;
}

TEST_F(Cli, TopLevelHelpExits0WithUsageOnStdout) {
    const ProcResult r = run_teleaid({"--help"});
    EXPECT_EQ(r.status, 0) << r;
    EXPECT_TRUE(contains(r.out, "usage: teleaid")) << r;
    for (const char* cmd : {"detect", "render", "evaluate", "demo"}) EXPECT_TRUE(contains(r.out, cmd)) << cmd;
}

// Counts are whole numbers: a fraction is refused, not truncated; --out-dir is the directory
// option, the old --out DIR of the directory commands still works and says so.
TEST_F(Cli, OptionsMeanOneThingEverywhere) {
    ProcResult r = run_teleaid({"demo", "--frames", "2.7", "--out-dir", path("demo")});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(contains(r.err, "--frames: not a whole number: '2.7'")) << r;
    EXPECT_FALSE(std::filesystem::exists(path("demo")));
    r = run_teleaid(
        {"replay", "--config", config_path(), "--log", path("r.jsonl"), "--source", "synthetic", "--frames", "1e2"});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(contains(r.err, "--frames: not a whole number: '1e2'")) << r;
    r = run_teleaid({"calibrate", "--make-target", "--out", path("card"), "--rows", "4", "--cols", "5", "--dpi", "50"});
    EXPECT_EQ(r.status, 0) << r;
    EXPECT_TRUE(contains(r.err, "'--out " + path("card") + "' is now '--out-dir " + path("card") + "'")) << r;
    EXPECT_TRUE(std::filesystem::exists(path("card") + "/target.toml"));
}

TEST_F(Cli, UnknownCommandExits2NamingIt) {
    const ProcResult r = run_teleaid({"bogus"});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(contains(r.err, "bogus")) << r;
    EXPECT_TRUE(contains(r.err, "usage: teleaid")) << r;
    EXPECT_TRUE(r.out.empty()) << r;
}

TEST_F(Cli, SubcommandHelpExits0) {
    for (const char* cmd : {"detect", "render", "evaluate"}) {
        SCOPED_TRACE(cmd);
        const ProcResult r = run_teleaid({cmd, "--help"});
        EXPECT_EQ(r.status, 0) << r;
        EXPECT_TRUE(contains(r.out, std::string("usage: teleaid ") + cmd)) << r;
    }
}

TEST_F(Cli, DetectBadUsageExits2) {
    {
        const ProcResult r = run_teleaid({"detect", "--config", config_path()});  // no image
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_TRUE(r.out.empty()) << r;
    }
    {
        const ProcResult r = run_teleaid({"detect", path("a.pgm")});  // no config
        EXPECT_EQ(r.status, 2) << r;
    }
    {
        const ProcResult r = run_teleaid({"detect", "--config", config_path(), "--frobnicate", path("a.pgm")});
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_TRUE(contains(r.err, "--frobnicate")) << r;
    }
    {
        const ProcResult r = run_teleaid({"detect", "--config", config_path(), "--repeat", "0", path("a.pgm")});
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_TRUE(contains(r.err, "--repeat")) << r;
    }
}

TEST_F(Cli, RenderBadUsageExits2) {
    {
        const ProcResult r =
            run_teleaid({"render", "--config", config_path(), "--pose", "0,0,450", "--out", path("a.pgm")});
        EXPECT_EQ(r.status, 2) << r;  // five numbers short of a pose
    }
    {
        const ProcResult r = run_teleaid({"render", "--config", config_path(), "--pose", "0,0,450,0,0,0", "--noise",
                                          "lots", "--out", path("a.pgm")});
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_TRUE(contains(r.err, "--noise")) << r;
    }
    {
        const ProcResult r = run_teleaid(
            {"render", "--config", config_path(), "--pose", "0,0,450,0,0,0", "--hide", "6", "--out", path("a.pgm")});
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_TRUE(contains(r.err, "--hide")) << r;
    }
    EXPECT_FALSE(std::filesystem::exists(path("a.pgm")));
}

// ---------------------------------------------------------------- render and detect

TEST_F(Cli, RenderWritesPgmAndTruth) {
    const ProcResult r = run_teleaid(
        {"render", "--config", config_path(), "--pose", "0,0,450,10,-15,20", "--noise", "1", "--out", path("a.pgm")});
    ASSERT_EQ(r.status, 0) << r;
    const std::string pgm = read_file(path("a.pgm"));
    ASSERT_GE(pgm.size(), 2u);
    EXPECT_EQ(pgm.substr(0, 2), "P5");
    const std::string header = "P5\n640 480\n255\n";
    EXPECT_EQ(pgm.substr(0, header.size()), header);
    EXPECT_EQ(pgm.size(), header.size() + 640u * 480u);

    const std::string truth = truth_of("a.pgm");
    ASSERT_TRUE(is_json_object(truth)) << truth;
    const auto T = matrix_member(truth, "T_camera_target");
    ASSERT_EQ(T.size(), 4u) << truth;
    for (const auto& row : T) EXPECT_EQ(row.size(), 4u) << truth;
    EXPECT_NEAR(T[0][3], 0.0, 1e-9);
    EXPECT_NEAR(T[1][3], 0.0, 1e-9);
    EXPECT_NEAR(T[2][3], 450.0, 1e-9);
    EXPECT_EQ(T[3], (std::vector<double>{0, 0, 0, 1}));
    const auto pts = matrix_member(truth, "points_px");
    ASSERT_EQ(pts.size(), 5u) << truth;
    for (const auto& p : pts) {
        ASSERT_EQ(p.size(), 2u);
        EXPECT_GT(p[0], 0.0);
        EXPECT_LT(p[0], 640.0);
        EXPECT_GT(p[1], 0.0);
        EXPECT_LT(p[1], 480.0);
    }
    // The truth is also printed.
    EXPECT_TRUE(contains(r.out, "\"T_camera_target\"")) << r;
}

TEST_F(Cli, DetectFindsRenderedTargetAccurately) {
    ASSERT_NO_FATAL_FAILURE(render("a.pgm", "0,0,450,10,-15,20"));
    const ProcResult r = run_teleaid({"detect", "--config", config_path(), path("a.pgm")});
    ASSERT_EQ(r.status, 0) << r;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 1u) << r;
    EXPECT_EQ(r.out.back(), '\n');
    const std::string& d = lines[0];
    ASSERT_TRUE(is_json_object(d)) << d;
    EXPECT_EQ(string_member(d, "image"), path("a.pgm"));
    EXPECT_EQ(raw_member(d, "found"), "true") << d;
    EXPECT_FALSE(has_member(d, "reason")) << d;
    EXPECT_FALSE(has_member(d, "time_us")) << "time_us without --repeat: " << d;
    const double rms = number_member(d, "reprojection_rms_px");
    EXPECT_GE(rms, 0.0) << d;
    EXPECT_LT(rms, 0.5) << d;
    expect_matches_truth(d, truth_of("a.pgm"));
}

TEST_F(Cli, DetectMultipleImagesOneLineEachInOrder) {
    ASSERT_NO_FATAL_FAILURE(render("a.pgm", "0,0,450,10,-15,20"));
    ASSERT_NO_FATAL_FAILURE(render("b.pgm", "30,-20,600,-20,10,170", {"--seed", "7"}));
    const ProcResult r =
        run_teleaid({"detect", "--config", config_path(), path("b.pgm"), path("a.pgm"), path("b.pgm")});
    ASSERT_EQ(r.status, 0) << r;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 3u) << r;
    const char* names[] = {"b.pgm", "a.pgm", "b.pgm"};
    for (int i = 0; i < 3; ++i) {
        SCOPED_TRACE(lines[i]);
        ASSERT_TRUE(is_json_object(lines[i]));
        EXPECT_EQ(string_member(lines[i], "image"), path(names[i]));
        EXPECT_EQ(raw_member(lines[i], "found"), "true");
        expect_matches_truth(lines[i], truth_of(names[i]));
    }
    EXPECT_EQ(raw_member(lines[0], "points_px"), raw_member(lines[2], "points_px")) << "same image, same answer";
}

TEST_F(Cli, DetectRepeatAddsPositiveTime) {
    ASSERT_NO_FATAL_FAILURE(render("a.pgm", "0,0,450,10,-15,20"));
    const ProcResult r = run_teleaid({"detect", "--config", config_path(), "--repeat", "5", path("a.pgm")});
    ASSERT_EQ(r.status, 0) << r;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 1u) << r;
    ASSERT_TRUE(is_json_object(lines[0])) << lines[0];
    EXPECT_EQ(raw_member(lines[0], "found"), "true") << lines[0];
    const double t = number_member(lines[0], "time_us");
    EXPECT_GT(t, 0.0) << lines[0];
    EXPECT_TRUE(std::isfinite(t)) << lines[0];
    expect_matches_truth(lines[0], truth_of("a.pgm"));
}

TEST_F(Cli, DetectTargetWithTwoHiddenRingsIsNotFound) {
    ASSERT_NO_FATAL_FAILURE(render("h.pgm", "0,0,450,10,-15,20", {"--hide", "2,4"}));
    const std::string truth = truth_of("h.pgm");
    const ProcResult r = run_teleaid({"detect", "--config", config_path(), path("h.pgm")});
    EXPECT_EQ(r.status, 0) << r;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 1u) << r;
    ASSERT_TRUE(is_json_object(lines[0])) << lines[0];
    EXPECT_EQ(string_member(lines[0], "image"), path("h.pgm"));
    EXPECT_EQ(raw_member(lines[0], "found"), "false") << lines[0];
    const std::string reason = raw_member(lines[0], "reason");
    ASSERT_GE(reason.size(), 3u) << lines[0];
    EXPECT_EQ(reason.front(), '"') << lines[0];
    EXPECT_FALSE(has_member(lines[0], "T_camera_target")) << lines[0];
}

// ---------------------------------------------------------------- bad images

TEST_F(Cli, DetectBadImagesReportedAndLaterImagesStillProcessed) {
    ASSERT_NO_FATAL_FAILURE(render("good.pgm", "0,0,450,10,-15,20"));
    const std::string header = "P5\n640 480\n255\n";
    ASSERT_NO_FATAL_FAILURE(write_file(path("truncated.pgm"), header + std::string(640 * 480 / 2, '\x80')));
    ASSERT_NO_FATAL_FAILURE(write_file(path("garbage.pgm"), "GIF89a this is not a netpbm file at all\n"));
    ASSERT_NO_FATAL_FAILURE(write_file(path("empty.pgm"), ""));
    for (const char* bad : {"truncated.pgm", "garbage.pgm", "empty.pgm", "missing.pgm"}) {
        SCOPED_TRACE(bad);
        const ProcResult r = run_teleaid({"detect", "--config", config_path(), path(bad), path("good.pgm")});
        EXPECT_EQ(r.status, 1) << r;
        EXPECT_TRUE(contains(r.err, path(bad))) << r;
        const auto lines = lines_of(r.out);
        ASSERT_EQ(lines.size(), 2u) << r;
        ASSERT_TRUE(is_json_object(lines[0])) << lines[0];
        EXPECT_EQ(string_member(lines[0], "image"), path(bad));
        EXPECT_EQ(raw_member(lines[0], "found"), "false") << lines[0];
        EXPECT_TRUE(has_member(lines[0], "reason")) << lines[0];
        ASSERT_TRUE(is_json_object(lines[1])) << lines[1];
        EXPECT_EQ(string_member(lines[1], "image"), path("good.pgm"));
        EXPECT_EQ(raw_member(lines[1], "found"), "true") << lines[1];
    }
}

TEST_F(Cli, DetectBadImageReasonsSayWhatIsWrong) {
    const std::string header = "P5\n640 480\n255\n";
    ASSERT_NO_FATAL_FAILURE(write_file(path("truncated.pgm"), header + std::string(640 * 480 / 2, '\x80')));
    ASSERT_NO_FATAL_FAILURE(write_file(path("empty.pgm"), ""));
    const ProcResult r = run_teleaid({"detect", "--config", config_path(), path("truncated.pgm"), path("empty.pgm")});
    EXPECT_EQ(r.status, 1) << r;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 2u) << r;
    EXPECT_TRUE(contains(string_member(lines[0], "reason"), "truncated")) << lines[0];
    EXPECT_TRUE(contains(string_member(lines[1], "reason"), "empty")) << lines[1];
}

TEST_F(Cli, DetectImageOfOtherSizeThanCameraIsNotFound) {
    // A clean 320x240 frame: readable, but not what the configured 640x480 camera delivers.
    std::string pgm = "P5\n320 240\n255\n";
    for (int y = 0; y < 240; ++y)
        for (int x = 0; x < 320; ++x) pgm += static_cast<char>(((x / 16 + y / 16) % 2) ? 200 : 20);
    ASSERT_NO_FATAL_FAILURE(write_file(path("small.pgm"), pgm));
    const ProcResult r = run_teleaid({"detect", "--config", config_path(), path("small.pgm")});
    EXPECT_EQ(r.status, 0) << r;  // the image was read
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 1u) << r;
    ASSERT_TRUE(is_json_object(lines[0])) << lines[0];
    EXPECT_EQ(raw_member(lines[0], "found"), "false") << lines[0];
    EXPECT_TRUE(contains(string_member(lines[0], "reason"), "size")) << lines[0];
}

// ---------------------------------------------------------------- bad configs

// Issue 14/16: a recording whose last frame is cut short ends the replay with the file and the
// frame named and a non-zero exit, after logging every whole frame (it used to reopen the file
// and replay its first frames forever, and crash on a freed frame pool).
TEST_F(Cli, ReplayOfARecordingWithATruncatedLastFrameExitsNonZeroNamingFileAndFrame) {
    render("still.pgm", "0,0,450,5,-5,10");
    const std::string pgm = read_file(path("still.pgm"));
    const std::size_t luma_bytes = 640u * 480u;
    ASSERT_GT(pgm.size(), luma_bytes);
    const std::string luma = pgm.substr(pgm.size() - luma_bytes);
    const std::string chroma(luma_bytes / 2, '\x80');
    std::string y4m = "YUV4MPEG2 W640 H480 F30:1 Ip A1:1 C420jpeg\n";
    constexpr int kWhole = 4;
    for (int k = 0; k < kWhole; ++k) y4m += "FRAME\n" + luma + chroma;
    y4m += "FRAME\n" + luma + chroma.substr(0, 1000);  // the last frame, cut inside its chroma
    {
        std::ofstream out(path("cut.y4m"), std::ios::binary);
        out << y4m;
    }
    const ProcResult r = run_teleaid({"replay", "--config", config_path(), "--log", path("log.jsonl"), path("cut.y4m")},
                                     std::chrono::seconds(60));
    ASSERT_FALSE(r.timed_out) << r;
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_NE(r.err.find(path("cut.y4m") + ": frame " + std::to_string(kWhole)), std::string::npos) << r;
    EXPECT_NE(r.err.find("truncated chroma"), std::string::npos) << r;
    const std::vector<std::string> lines = lines_of(read_file(path("log.jsonl")));
    ASSERT_EQ(lines.size(), static_cast<std::size_t>(kWhole)) << "every whole frame is logged, once";
    for (int k = 0; k < kWhole; ++k) {
        EXPECT_EQ(raw_member(lines[static_cast<std::size_t>(k)], "frame"), std::to_string(k))
            << lines[static_cast<std::size_t>(k)];
        EXPECT_EQ(raw_member(lines[static_cast<std::size_t>(k)], "found"), "true")
            << lines[static_cast<std::size_t>(k)];
    }
}

TEST_F(Cli, VersionPrintsTheProjectVersion) {
    for (const char* flag : {"--version", "-V"}) {
        const ProcResult r = run_teleaid({flag});
        EXPECT_EQ(r.status, 0) << r;
        EXPECT_EQ(r.out, std::string("teleaid ") + TELEAID_VERSION + "\n") << r;
    }
}

TEST_F(Cli, OptionEqualsValueMeansTheSameAsTwoWords) {
    render("a.pgm", "0,0,450,0,0,0");
    const ProcResult two = run_teleaid({"detect", "--config", config_path(), path("a.pgm")});
    const ProcResult eq = run_teleaid({"detect", "--config=" + config_path(), path("a.pgm")});
    ASSERT_EQ(two.status, 0) << two;
    ASSERT_EQ(eq.status, 0) << eq;
    EXPECT_EQ(raw_member(lines_of(eq.out).at(0), "points_px"), raw_member(lines_of(two.out).at(0), "points_px"));
}

// Issue 13: stdout carries only data. A warning (here: the configured font is missing) goes to
// stderr, so `replay --log -` stays parseable JSON lines.
TEST_F(Cli, WarningsGoToStderrAndStdoutStaysJsonLines) {
    std::string config = read_file(config_path());
    const std::string key = "font = \"/usr/share/consolefonts/Lat15-Terminus32x16.psf.gz\"";
    ASSERT_NE(config.find(key), std::string::npos);
    config.replace(config.find(key), key.size(), "font = \"" + path("no-such-font.psf") + "\"");
    const std::string fb_key = "file = \"out/framebuffer.raw\"";
    ASSERT_NE(config.find(fb_key), std::string::npos);
    config.replace(config.find(fb_key), fb_key.size(), "file = \"" + path("fb.raw") + "\"");
    {
        std::ofstream out(path("nofont.toml"));
        out << config;
    }
    const ProcResult r = run_teleaid({"replay", "--config", path("nofont.toml"), "--source", "synthetic", "--frames",
                                      "5", "--log", "-", "--snapshots", path("shots"), "--every", "5"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("no-such-font.psf"), std::string::npos) << "the warning is on stderr\n" << r;
    const std::vector<std::string> lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 5u) << r;
    for (const std::string& line : lines) {
        EXPECT_EQ(line.front(), '{') << line;
        EXPECT_EQ(line.back(), '}') << line;
        EXPECT_FALSE(raw_member(line, "frame").empty()) << line;
    }
}

// Trial mode (issue 12 part 2): a schedule, then a report of a known trial file.
TEST_F(Cli, TrialsScheduleAndReport) {
    const ProcResult sched =
        run_teleaid({"trials", "schedule", "--subjects", "2", "--seed", "9", "--out", path("s.toml")});
    ASSERT_EQ(sched.status, 0) << sched;
    const std::string toml = read_file(path("s.toml"));
    std::size_t tables = 0;
    for (std::size_t at = toml.find("[[trial]]"); at != std::string::npos; at = toml.find("[[trial]]", at + 1))
        ++tables;
    EXPECT_EQ(tables, 32u) << "2 subjects x 8 locations x with/without";

    // Subject 1, n = 2 per condition: times 10, 14 (mean 12, s 2.828…) with, 30, 34 without.
    std::string csv =
        "subject,trial,start_location,aid,time_s,position_error_cm,orientation_error_deg\n"
        "1,1,1,yes,10,0.1,0.5\n1,2,2,yes,14,0.3,0.7\n1,3,1,no,30,1.0,2.0\n1,4,2,no,34,1.4,2.5\n";
    {
        std::ofstream out(path("t.csv"));
        out << csv;
    }
    const ProcResult rep = run_teleaid({"trials", "report", "--in", path("t.csv"), "--out-dir", path("rep")});
    ASSERT_EQ(rep.status, 0) << rep;
    const std::string json = read_file(path("rep/summary.json"));
    EXPECT_NE(json.find("\"subject\": 1, \"aid\": \"yes\", \"measure\": \"time_s\", \"n\": 2, \"mean\": 12,"),
              std::string::npos)
        << json;
    // c = t(0.995, 1) * s / sqrt(2) = 63.657 * 2.828 / 1.414 = 127.3: the ranges overlap.
    EXPECT_NE(json.find("\"c\": 127.3"), std::string::npos) << json;
    EXPECT_TRUE(std::filesystem::is_regular_file(path("rep/summary.csv")));
    EXPECT_GT(std::filesystem::file_size(path("rep/summary.png")), 1000u);

    {
        std::ofstream out(path("bad.csv"));
        out << csv << "1,5,3,yes,fast,0.1,0.5\n";
    }
    const ProcResult bad = run_teleaid({"trials", "report", "--in", path("bad.csv"), "--out-dir", path("rep2")});
    EXPECT_EQ(bad.status, 1) << bad;
    EXPECT_NE(bad.err.find(path("bad.csv") + ":6: time_s: not a number"), std::string::npos) << bad;
    EXPECT_FALSE(std::filesystem::exists(path("rep2/summary.json"))) << "nothing written from a bad file";
}

// Issue 13: `record` writes the camera's raw frames as Y4M, which replay reads back.
TEST_F(Cli, RecordWritesTheCamerasFramesThatReplayReadsBack) {
    const ProcResult rec = run_teleaid({"record", "--out", path("cam.y4m"), "--frames", "6"});
    ASSERT_EQ(rec.status, 0) << rec;
    EXPECT_NE(rec.err.find("6 frames of 640x480"), std::string::npos) << rec;
    EXPECT_NE(rec.err.find("teleaid record: from synthetic"), std::string::npos) << "which camera it records" << rec;
    const std::string y4m = read_file(path("cam.y4m"));
    ASSERT_EQ(y4m.compare(0, 20, "YUV4MPEG2 W640 H480 "), 0) << y4m.substr(0, 40);
    const std::size_t header = y4m.find('\n') + 1;
    EXPECT_EQ(y4m.size(), header + 6 * (6 + 640u * 480u)) << "six whole mono frames";
    const ProcResult rep =
        run_teleaid({"replay", "--config", config_path(), "--log", path("log.jsonl"), path("cam.y4m")});
    ASSERT_EQ(rep.status, 0) << rep;
    const std::vector<std::string> lines = lines_of(read_file(path("log.jsonl")));
    ASSERT_EQ(lines.size(), 6u);
    int found = 0;
    for (const std::string& l : lines) found += raw_member(l, "found") == "true";
    EXPECT_GE(found, 1) << "the synthetic camera's card is found in its own recording";
    EXPECT_EQ(run_teleaid({"record", "--out", path("x.y4m")}).status, 2) << "--frames or --seconds is needed";
}

// Issue 14: `replay --panel` runs the panel through the service's own housekeeping
// (pipeline/housekeeper.hpp): the goal and the settings are saved as `run` saves them, and read
// back at the next start.
TEST_F(Cli, ReplayPanelSavesAndRestoresTheOperatorsGoalAndSettingsAsTheServiceDoes) {
    const std::string config = path("panel.toml"), script = path("buttons.script");
    write_file(config, "[buttons]\nkind = \"script\"\nscript = \"" + script +
                           "\"\nscript_realtime = false\n[goal]\nfile = \"" + path("goal.toml") +
                           "\"\nstate_file = \"" + path("state.toml") + "\"\n");
    write_file(script, "0 command toggle_crosshairs\n0 command set_goal_to_object\n0 command save_goal\n");
    const std::vector<std::string> args = {"replay",          "--config", config,     "--log",
                                           path("log.jsonl"), "--panel",  "--source", "synthetic",
                                           "--trajectory",    "still",    "--frames", "40"};
    ProcResult r = run_teleaid(args);
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_TRUE(contains(r.err, "panel: crosshairs off")) << r;
    EXPECT_TRUE(contains(r.err, "goal: 'object-frame' saved to " + path("goal.toml"))) << r;
    EXPECT_TRUE(contains(read_file(path("goal.toml")), "object-frame"));
    EXPECT_TRUE(contains(read_file(path("state.toml")), "crosshairs = false")) << read_file(path("state.toml"));
    std::vector<std::string> lines = lines_of(read_file(path("log.jsonl")));
    ASSERT_EQ(lines.size(), 40u);
    EXPECT_TRUE(has_member(lines.back(), "error")) << "the goal set from the panel is in use: " << lines.back();

    // The next start reads both back: the goal from its first frame, no command needed.
    write_file(script, "# nothing pressed\n");
    r = run_teleaid(args);
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_TRUE(contains(r.err, "goal: 'object-frame' loaded from " + path("goal.toml"))) << r;
    lines = lines_of(read_file(path("log.jsonl")));
    ASSERT_FALSE(lines.empty());
    EXPECT_TRUE(has_member(lines.front(), "error")) << lines.front();
    EXPECT_TRUE(contains(read_file(path("state.toml")), "crosshairs = false")) << "the final save keeps the settings";

    // A save that fails is the replay's failure, as it is the service's.
    write_file(config, "[buttons]\nkind = \"script\"\nscript = \"" + script +
                           "\"\nscript_realtime = false\n[goal]\nstate_file = \"" + path("no-such-dir/state.toml") +
                           "\"\n");
    r = run_teleaid(args);
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "no-such-dir")) << r;
}

// Issue 13: check-config lists every problem of a file, each as FILE:LINE: key, in line order,
// not only the first; a key that fails keeps its default, so one mistake hides no other.
TEST_F(Cli, CheckConfigListsEveryProblemWithFileLineAndKey) {
    const std::string file = path("three.toml");
    write_file(file,
               "[camera]\n"
               "fx = -5\n"           // 2: out of range
               "width = \"wide\"\n"  // 3: wrong type, same section
               "[tracker]\n"
               "min_window_px = 40\n"
               "[display]\n"
               "video_scal = 3\n"  // 7: unknown key
               "[aid]\n"
               "crosshairs = true\n");
    const ProcResult r = run_teleaid({"check-config", file});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(r.out.empty()) << r;
    const std::vector<std::string> lines = lines_of(r.err);
    ASSERT_EQ(lines.size(), 3u) << r;
    EXPECT_EQ(lines[0].rfind(file + ":2: key 'camera.fx': ", 0), 0u) << lines[0];
    EXPECT_EQ(lines[1].rfind(file + ":3: key 'camera.width': expected an integer", 0), 0u) << lines[1];
    EXPECT_EQ(lines[2].rfind(file + ":7: unknown key 'display.video_scal'", 0), 0u) << lines[2];

    // An unknown section does not stop the reading either.
    write_file(file, "[camra]\nfx = 1\n[pose]\nmax_iterations = 0\n");
    const ProcResult two = run_teleaid({"check-config", file});
    EXPECT_EQ(two.status, 1) << two;
    ASSERT_EQ(lines_of(two.err).size(), 2u) << two;
    EXPECT_TRUE(contains(two.err, file + ":1: unknown section '[camra]'")) << two;
    EXPECT_TRUE(contains(two.err, file + ":4: key 'pose.max_iterations': must be in 1..1000, got 0")) << two;
}

// Issue 12: check-config covers [scene_source] like [source]: a malformed key is FILE:LINE: key,
// and what cannot start (a recording that is not there, a layout that does not show it) is listed.
TEST_F(Cli, CheckConfigCoversTheSceneSource) {
    const std::string file = path("scene.toml");
    write_file(file, "[display]\nlayout = \"paper\"\n[scene_source]\nkind = \"y4m\"\nwidth = \"wide\"\n");
    ProcResult r = run_teleaid({"check-config", file});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, file + ":5: key 'scene_source.width': expected an integer")) << r;

    write_file(file,
               "[display]\nlayout = \"paper\"\n[scene_source]\nkind = \"y4m\"\npath = \"" + path("none.y4m") + "\"\n");
    r = run_teleaid({"check-config", file});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "scene_source.path: ")) << r;
    EXPECT_TRUE(contains(r.err, "none.y4m")) << r;

    write_file(file, "[scene_source]\nkind = \"synthetic\"\n");  // layout "centre" shows no scene
    r = run_teleaid({"check-config", file});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "scene_source: the scene camera is shown only with display.layout = \"paper\"")) << r;

    // The framebuffer file in the test's own directory: the default (out/framebuffer.raw, relative
    // to the working directory) may hold another run's file, which check-config rightly refuses.
    write_file(file, "[display]\nlayout = \"paper\"\nfile = \"" + path("fb.raw") +
                         "\"\n[scene_source]\nkind = \"synthetic\"\nfps = 30\n");
    r = run_teleaid({"check-config", file});
    EXPECT_EQ(r.status, 0) << r;
}

// Issue 13: `run` without --config takes the installed /etc/teleaid/teleaid.toml, and says so;
// where there is none it refuses with what to do, rather than start the embedded default.
TEST_F(Cli, RunWithoutConfigNeedsTheInstalledOne) {
    if (std::filesystem::exists("/etc/teleaid/teleaid.toml")) GTEST_SKIP() << "an installed config exists here";
    const ProcResult r = run_teleaid({"run"}, std::chrono::seconds(30));
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "no --config given and no /etc/teleaid/teleaid.toml installed")) << r;
    EXPECT_TRUE(contains(r.err, "--config FILE")) << r;
}

TEST_F(Cli, ConfigWithUnknownKeyNamesFileLineAndKey) {
    ASSERT_NO_FATAL_FAILURE(write_file(path("unknown.toml"), "# a comment first\n[camera]\nfxx = 3\n"));
    const ProcResult r = run_teleaid({"detect", "--config", path("unknown.toml"), path("a.pgm")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("unknown.toml") + ":3")) << r;
    EXPECT_TRUE(contains(r.err, "fxx")) << r;
    EXPECT_TRUE(r.out.empty()) << r;
}

TEST_F(Cli, ConfigSyntaxErrorNamesFileAndLine) {
    ASSERT_NO_FATAL_FAILURE(write_file(path("syntax.toml"), "[camera]\nwidth = 640\nheight = = 480\n"));
    const ProcResult r = run_teleaid({"detect", "--config", path("syntax.toml"), path("a.pgm")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("syntax.toml") + ":3")) << r;
    EXPECT_TRUE(r.out.empty()) << r;
}

TEST_F(Cli, ConfigWrongTypeNamesKey) {
    ASSERT_NO_FATAL_FAILURE(write_file(path("type.toml"), "[camera]\nfx = \"a\"\n"));
    const ProcResult r = run_teleaid({"detect", "--config", path("type.toml"), path("a.pgm")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("type.toml") + ":2")) << r;
    EXPECT_TRUE(contains(r.err, "fx")) << r;
    EXPECT_TRUE(r.out.empty()) << r;
}

TEST_F(Cli, MissingConfigFileExits1NamingIt) {
    const ProcResult r = run_teleaid({"detect", "--config", path("nope.toml"), path("a.pgm")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("nope.toml"))) << r;
}

TEST_F(Cli, RenderAndEvaluateRefuseBadConfigToo) {
    ASSERT_NO_FATAL_FAILURE(write_file(path("unknown.toml"), "[camera]\nfxx = 3\n"));
    {
        const ProcResult r = run_teleaid(
            {"render", "--config", path("unknown.toml"), "--pose", "0,0,450,0,0,0", "--out", path("a.pgm")});
        EXPECT_EQ(r.status, 1) << r;
        EXPECT_TRUE(contains(r.err, path("unknown.toml") + ":2")) << r;
        EXPECT_FALSE(std::filesystem::exists(path("a.pgm")));
    }
    {
        const ProcResult r =
            run_teleaid({"evaluate", "--config", path("unknown.toml"), "--count", "1", "--negatives", "0"});
        EXPECT_EQ(r.status, 1) << r;
        EXPECT_TRUE(contains(r.err, "fxx")) << r;
    }
}

TEST_F(Cli, RenderIntoMissingDirectoryExits1) {
    const std::string out = path("no/such/dir/a.pgm");
    const ProcResult r = run_teleaid({"render", "--config", config_path(), "--pose", "0,0,450,0,0,0", "--out", out});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, out)) << r;
}

// ---------------------------------------------------------------- evaluate

TEST_F(Cli, EvaluateSmallRunMeetsTargets) {
    const ProcResult r = run_teleaid({"evaluate", "--count", "20", "--negatives", "6", "--seed", "3"});
    EXPECT_EQ(r.status, 0) << r;
    const auto lines = lines_of(r.out);
    ASSERT_FALSE(lines.empty()) << r;
    const std::string& s = lines.back();
    ASSERT_TRUE(is_json_object(s)) << s;
    EXPECT_EQ(number_member(s, "images"), 20) << s;
    EXPECT_EQ(number_member(s, "negatives"), 6) << s;
    EXPECT_GE(number_member(s, "detection_rate"), 0.9) << s;
    EXPECT_EQ(raw_member(s, "wrong"), "0") << s;
    EXPECT_EQ(raw_member(s, "found_on_negatives"), "0") << s;
    EXPECT_EQ(number_member(s, "detected") + number_member(s, "missed") + number_member(s, "wrong"), 20) << s;
}

// The engineer keeps the scenes that failed to look at: the folder is made if missing, and one that
// cannot be made is said before any scene is rendered.
TEST_F(Cli, EvaluateSavesTheFailedScenesIntoAFolderItMakes) {
    // Seed 7's first small scene is missed (rings 6 px across, σ 1.7 px of blur, contrast 0.42).
    const std::string dir = path("failures/small");
    ProcResult r = run_teleaid({"evaluate", "--envelope", "small", "--count", "1", "--negatives", "0", "--seed", "7",
                                "--no-time-budget", "--save-failures", dir});
    ASSERT_EQ(r.status, 0) << r;
    ASSERT_EQ(number_member(lines_of(r.out).back(), "missed"), 1) << r;
    EXPECT_EQ(read_file(dir + "/scene_0.pgm").rfind("P5", 0), 0u);
    write_file(path("plain"), "not a folder\n");
    r = run_teleaid({"evaluate", "--count", "1", "--negatives", "0", "--save-failures", path("plain/sub")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "--save-failures: " + path("plain/sub") + ": cannot create")) << r;
    EXPECT_FALSE(contains(r.out, "{")) << r;
}

// The trajectory's camera as the measuring engineer sets it: defocus, noise, the exposure told.
TEST_F(Cli, EvaluateATrajectoryUnderAWorseCamera) {
    ProcResult r = run_teleaid({"evaluate", "--trajectory", "fast", "--frames", "20", "--defocus", "1.5", "--noise",
                                "4", "--tell-exposure", "--log", path("fast.jsonl")});
    ASSERT_EQ(r.status, 0) << r;
    const std::string s = lines_of(r.out).back();
    ASSERT_TRUE(is_json_object(s)) << s;
    EXPECT_EQ(number_member(s, "frames"), 20) << s;
    EXPECT_GE(number_member(s, "correct_on_visible"), 18) << s;
    EXPECT_EQ(raw_member(s, "wrong"), "0") << s;
    EXPECT_EQ(lines_of(read_file(path("fast.jsonl"))).size(), 20u);
    r = run_teleaid({"evaluate", "--trajectory", "fast", "--defocus", "9"});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(contains(r.err, "--defocus is 0..5 px")) << r;
    EXPECT_FALSE(contains(r.out, "{")) << r;
}

// ---------------------------------------------------------------- demo

// The README's first command: the live pipeline on the synthetic camera into a file-backed
// framebuffer, the operator's screen saved as pictures, every frame scored against the truth.
TEST_F(Cli, DemoShowsTheTrackedTargetOnTheScreenItSaves) {
    const ProcResult r =
        run_teleaid({"demo", "--frames", "90", "--every", "30", "--out-dir", path("demo")}, std::chrono::seconds(120));
    ASSERT_EQ(r.status, 0) << r;
    // Which frames are shown depends on the machine's speed (late frames are dropped).
    int pictures = 0;
    for (const auto& entry : std::filesystem::directory_iterator(path("demo"))) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("screen_", 0) != 0 || entry.path().extension() != ".png") continue;
        const std::string picture = read_file(entry.path().string());
        EXPECT_GT(picture.size(), 10000u) << name;  // a screen, not an empty image
        EXPECT_EQ(picture.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << name;
        ++pictures;
    }
    EXPECT_GE(pictures, 2);
    const std::string summary = lines_of(read_file(path("demo/summary.json"))).at(0);
    ASSERT_TRUE(is_json_object(summary)) << summary;
    // The source's 90 frames are shown or dropped (late, behind a newer one); a frame or two
    // may be in flight when the run ends.
    const double accounted = number_member(summary, "shown") + number_member(summary, "dropped");
    EXPECT_LE(accounted, 90) << summary;
    EXPECT_GE(accounted, 85) << summary;
    EXPECT_EQ(raw_member(summary, "wrong_poses"), "0") << summary;
    EXPECT_GT(number_member(summary, "visible_frames"), 30) << summary;
    EXPECT_GE(number_member(summary, "found_when_visible"), 0.95 * number_member(summary, "visible_frames")) << summary;
    EXPECT_EQ(lines_of(read_file(path("demo/replay.jsonl"))).size(),
              static_cast<std::size_t>(number_member(summary, "shown")));
}

// ---------------------------------------------------------------- faults and bad input (issue 16)

// Item 6: what is not a regular file is refused at once, never waited on.
TEST_F(Cli, CheckConfigRefusesADirectoryAndAFifo) {
    ASSERT_EQ(::mkdir(path("conf.d").c_str(), 0700), 0);
    ProcResult r = run_teleaid({"check-config", path("conf.d")}, std::chrono::seconds(30));
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "a directory")) << r;
    EXPECT_FALSE(contains(r.out, "ok")) << r;

    ASSERT_EQ(::mkfifo(path("conf.fifo").c_str(), 0600), 0);
    r = run_teleaid({"check-config", path("conf.fifo")}, std::chrono::seconds(30));
    EXPECT_FALSE(r.timed_out) << "blocked on a FIFO";
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("conf.fifo") + ": a FIFO")) << r;
}

TEST_F(Cli, AConfigLargerThanOneMebibyteIsRefused) {
    std::string big = "# padding\n";
    while (big.size() <= (1u << 20)) big += "# " + std::string(77, 'x') + "\n";
    ASSERT_NO_FATAL_FAILURE(write_file(path("big.toml"), big));
    const ProcResult r = run_teleaid({"check-config", path("big.toml")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "larger than 1 MiB")) << r;
}

TEST_F(Cli, AFifoAsRecordingOrGoalFileIsRefusedAtOnce) {
    ASSERT_EQ(::mkfifo(path("video.y4m").c_str(), 0600), 0);
    ProcResult r = run_teleaid({"replay", "--config", config_path(), "--log", path("log.jsonl"), path("video.y4m")},
                               std::chrono::seconds(30));
    EXPECT_FALSE(r.timed_out) << "blocked on a FIFO";
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "a FIFO")) << r;

    ASSERT_EQ(::mkfifo(path("goal.toml").c_str(), 0600), 0);
    ASSERT_NO_FATAL_FAILURE(write_file(path("c.toml"), "[goal]\nfile = \"" + path("goal.toml") + "\"\n"));
    r = run_teleaid({"check-config", path("c.toml")}, std::chrono::seconds(30));
    EXPECT_FALSE(r.timed_out) << "blocked on a FIFO";
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("goal.toml") + ": a FIFO")) << r;
}

// Item 2: check-config refuses what cannot start, whatever the devices do.
TEST_F(Cli, CheckConfigRefusesAFileSourceWithoutAUsablePath) {
    ASSERT_NO_FATAL_FAILURE(write_file(path("y4m.toml"), "[source]\nkind = \"y4m\"\n"));
    ProcResult r = run_teleaid({"check-config", path("y4m.toml")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "source.path")) << r;

    ASSERT_NO_FATAL_FAILURE(
        write_file(path("pgm.toml"), "[source]\nkind = \"pgm_dir\"\npath = \"" + path("nope") + "\"\n"));
    r = run_teleaid({"check-config", path("pgm.toml")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, path("nope"))) << r;

    // And `run` refuses it at once instead of retrying for ever.
    r = run_teleaid({"run", "--config", path("y4m.toml")}, std::chrono::seconds(30));
    EXPECT_FALSE(r.timed_out);
    EXPECT_EQ(r.status, 1) << r;

    ASSERT_NO_FATAL_FAILURE(write_file(path("ok.toml"), "[source]\nkind = \"pgm_dir\"\npath = \"" + dir_ +
                                                            "\"\n"
                                                            "[display]\nkind = \"file\"\nfile = \"" +
                                                            path("fb.raw") + "\"\n"));
    r = run_teleaid({"check-config", path("ok.toml")});
    EXPECT_EQ(r.status, 0) << r;
}

// Item 3: [display] file naming a file that is not teleaid's, or a symlink, is refused and the
// file is left as it was.
TEST_F(Cli, CheckConfigRefusesAFramebufferFileThatIsNotOurs) {
    ASSERT_NO_FATAL_FAILURE(write_file(path("precious.txt"), "the operator's notes\n"));
    ASSERT_NO_FATAL_FAILURE(
        write_file(path("fb.toml"), "[display]\nkind = \"file\"\nfile = \"" + path("precious.txt") + "\"\n"));
    ProcResult r = run_teleaid({"check-config", path("fb.toml")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "not a teleaid framebuffer file")) << r;

    ASSERT_EQ(::symlink(path("precious.txt").c_str(), path("link.raw").c_str()), 0);
    ASSERT_NO_FATAL_FAILURE(
        write_file(path("fb.toml"), "[display]\nkind = \"file\"\nfile = \"" + path("link.raw") + "\"\n"));
    r = run_teleaid({"check-config", path("fb.toml")});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(contains(r.err, "symbolic link")) << r;
    EXPECT_EQ(read_file(path("precious.txt")), "the operator's notes\n");
}

// Item 7: --frames takes a whole number in range, else a clear error and exit 2 (not a run for ever).
TEST_F(Cli, ReplayRefusesFrameCountsOutOfRange) {
    for (const std::string bad : {"-1", "1e12", "0", "2.5", "many"}) {
        const ProcResult r = run_teleaid(
            {"replay", "--config", config_path(), "--log", path("log.jsonl"), "--source", "synthetic", "--frames", bad},
            std::chrono::seconds(30));
        EXPECT_EQ(r.status, 2) << bad << ": " << r;
        EXPECT_TRUE(contains(r.err, "--frames: ") && contains(r.err, "whole number")) << bad << ": " << r;
    }
    const ProcResult r = run_teleaid({"replay", "--config", config_path(), "--log", path("log.jsonl"), "--source",
                                      "synthetic", "--frames", "9000000"},
                                     std::chrono::seconds(30));
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(contains(r.err, "GiB")) << r;
}

}  // namespace
