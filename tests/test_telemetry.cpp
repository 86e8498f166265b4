// Telemetry (issue 15): the datagram's text, the UDP sender (drops, unreachable destinations,
// bad addresses), the [telemetry] section, and end to end the replay's datagrams against its
// own per-frame log, received on the loopback.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/json_value.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/telemetry/datagram.hpp"
#include "teleaid/telemetry/endpoint.hpp"
#include "teleaid/telemetry/json_writer.hpp"
#include "teleaid/telemetry/udp_sender.hpp"

#ifndef TELEAID_BINARY
#error "TELEAID_BINARY must be defined to the path of the teleaid executable"
#endif

namespace teleaid {
namespace {

using telemetry::encode_datagram;
using telemetry::FrameReport;
using telemetry::kMaxDatagramBytes;
using telemetry::SendStamp;
using test::JsonValue;
using test::parse_json;

JsonValue parsed(std::string_view text) {
    std::string error;
    auto v = parse_json(text, &error);
    EXPECT_TRUE(v.has_value()) << error << "\n" << text;
    return v ? *v : JsonValue{};
}

FrameReport tracking_report() {
    FrameReport r;
    r.frame = 41;
    r.sequence = 1041;
    r.capture_ns = 123'456'789'012;
    r.state = "track";
    r.found = true;
    r.degraded = true;
    r.T_camera_target = {0.1,
                         -0.2,
                         0.97467943448089633,
                         12.345678901234567,
                         1.0 / 3.0,
                         2.0 / 3.0,
                         -1e-17,
                         -33.5,
                         -0.0,
                         7e-300,
                         0.5,
                         450.00000000000006,
                         0,
                         0,
                         0,
                         1};
    r.has_goal = true;
    r.goal = "bin \"A\"\\left";
    r.has_error = true;
    r.error = {1.0 / 7.0, -2.5, 1e-9, 0.30000000000000004, -179.99999999999997, 3.0e-5};
    r.within_tolerance = true;
    return r;
}

// ---------------------------------------------------------------- the datagram's text

TEST(TelemetryDatagram, EveryFieldReadsBackExactly) {
    const FrameReport r = tracking_report();
    const SendStamp stamp{7, 123'456'999'000, 1'766'000'000'123'456'789};
    char buf[kMaxDatagramBytes];
    const std::size_t n = encode_datagram(r, stamp, buf);
    ASSERT_GT(n, 0u);
    const JsonValue d = parsed(std::string_view(buf, n));
    ASSERT_EQ(d.kind, JsonValue::Kind::object);
    EXPECT_EQ(d["v"].number, 1);
    EXPECT_EQ(d["seq"].text, "7");
    EXPECT_EQ(d["frame"].text, "41");
    EXPECT_EQ(d["sequence"].text, "1041");
    EXPECT_EQ(d["capture_ns"].text, "123456789012");
    EXPECT_EQ(d["sent_ns"].text, "123456999000");
    EXPECT_EQ(d["sent_realtime_ns"].text, "1766000000123456789");
    EXPECT_EQ(d["state"].text, "track");
    EXPECT_TRUE(d["found"].boolean);
    EXPECT_TRUE(d["degraded"].boolean);
    ASSERT_EQ(d["T_camera_target"].array.size(), 16u);
    for (std::size_t i = 0; i < 16; ++i) {
        const JsonValue& e = d["T_camera_target"].array[i];
        ASSERT_EQ(e.kind, JsonValue::Kind::number) << i;
        // Shortest round-trip text: the same double, bit for bit.
        EXPECT_EQ(e.number, r.T_camera_target[i]) << i << ": " << e.text;
        EXPECT_EQ(std::signbit(e.number), std::signbit(r.T_camera_target[i])) << i;
    }
    EXPECT_EQ(d["goal"].text, "bin \"A\"\\left");
    const JsonValue& e = d["error"];
    EXPECT_EQ(e["x_mm"].number, r.error.x_mm);
    EXPECT_EQ(e["y_mm"].number, r.error.y_mm);
    EXPECT_EQ(e["z_mm"].number, r.error.z_mm);
    EXPECT_EQ(e["pitch_deg"].number, r.error.pitch_deg);
    EXPECT_EQ(e["yaw_deg"].number, r.error.yaw_deg);
    EXPECT_EQ(e["roll_deg"].number, r.error.roll_deg);
    EXPECT_EQ(e.members.size(), 6u);
    EXPECT_TRUE(d["within_tolerance"].boolean);
    EXPECT_EQ(buf[n - 1], '}') << "one object, no newline";
}

TEST(TelemetryDatagram, WithoutPoseOrGoalItCarriesNeither) {
    FrameReport r;
    r.state = "acquire";
    char buf[kMaxDatagramBytes];
    const std::size_t n = encode_datagram(r, SendStamp{}, buf);
    const JsonValue d = parsed(std::string_view(buf, n));
    EXPECT_EQ(d["state"].text, "acquire");
    EXPECT_FALSE(d["found"].boolean);
    EXPECT_EQ(d["found"].kind, JsonValue::Kind::boolean);
    EXPECT_FALSE(d.has("T_camera_target"));
    EXPECT_FALSE(d.has("goal"));
    EXPECT_FALSE(d.has("error"));
    EXPECT_FALSE(d.has("within_tolerance"));

    // A goal but no pose: the goal's name, no error.
    r.has_goal = true;
    r.goal = "g";
    const JsonValue g = parsed(std::string_view(buf, encode_datagram(r, SendStamp{}, buf)));
    EXPECT_EQ(g["goal"].text, "g");
    EXPECT_FALSE(g.has("error"));
}

TEST(TelemetryDatagram, TheLargestPossibleDatagramFitsAndParses) {
    FrameReport r;
    r.frame = r.sequence = std::numeric_limits<std::uint64_t>::max();
    r.capture_ns = std::numeric_limits<std::int64_t>::min();
    r.state = "not_tracking";
    r.found = r.degraded = r.has_goal = r.has_error = r.within_tolerance = true;
    // The longest shortest-form double, everywhere.
    const double longest = -2.2250738585072014e-308;
    r.T_camera_target.fill(longest);
    r.error = {longest, longest, longest, longest, longest, longest};
    // AidFrame::goal_name holds 47 bytes; control characters take 6 each once escaped.
    const std::string goal(47, '\x01');
    r.goal = goal;
    const SendStamp stamp{std::numeric_limits<std::uint64_t>::max(), std::numeric_limits<std::int64_t>::min(),
                          std::numeric_limits<std::int64_t>::min()};
    char buf[4096];
    const std::size_t n = encode_datagram(r, stamp, buf);
    ASSERT_GT(n, 0u);
    EXPECT_LT(n, kMaxDatagramBytes) << std::string_view(buf, n);
    const JsonValue d = parsed(std::string_view(buf, n));
    EXPECT_EQ(d["goal"].text, goal);
    EXPECT_EQ(d["T_camera_target"].array.at(15).number, longest);
    EXPECT_EQ(d["seq"].text, "18446744073709551615");
    EXPECT_EQ(d["capture_ns"].text, "-9223372036854775808");
    // And into exactly kMaxDatagramBytes, the sink's buffer.
    EXPECT_EQ(encode_datagram(r, stamp, std::span<char>(buf, kMaxDatagramBytes)), n);
}

TEST(TelemetryDatagram, ABufferTooSmallGivesNothingRatherThanATruncatedObject) {
    const FrameReport r = tracking_report();
    char buf[kMaxDatagramBytes];
    const std::size_t n = encode_datagram(r, SendStamp{}, buf);
    ASSERT_GT(n, 10u);
    EXPECT_EQ(encode_datagram(r, SendStamp{}, std::span<char>(buf, n - 1)), 0u);
    EXPECT_EQ(encode_datagram(r, SendStamp{}, std::span<char>(buf, n)), n);
}

TEST(TelemetryJsonWriter, NumbersAreShortestRoundTripAndNonFiniteIsNull) {
    char buf[256];
    telemetry::JsonWriter w(buf);
    w.begin_array().number(0.1).number(450.0).number(-0.0).number(1e21).number(NAN).number(-INFINITY).end_array();
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w.text(), "[0.1, 450, -0, 1e+21, null, null]");
    char n[telemetry::kMaxNumberChars];
    EXPECT_EQ(std::string(n, telemetry::format_number(0.30000000000000004, n)), "0.30000000000000004");
}

TEST(TelemetryJsonWriter, StringsStayValidUtf8AndEscaped) {
    char buf[256];
    telemetry::JsonWriter w(buf);
    // Valid two- and three-byte sequences pass; a lone continuation byte, a truncated sequence
    // and an overlong '/' become U+FFFD.
    w.begin_array()
        .string("caf\xc3\xa9 \xe2\x86\x92 ok")
        .string("a\x80z")
        .string("\xe2\x86")
        .string("\xc0\xaf")
        .string("t\tn\n")
        .end_array();
    ASSERT_TRUE(w.ok());
    const JsonValue v = parsed(w.text());
    ASSERT_EQ(v.array.size(), 5u);
    EXPECT_EQ(v.array[0].text, "caf\xc3\xa9 \xe2\x86\x92 ok");
    EXPECT_EQ(v.array[1].text, "a\xef\xbf\xbdz");
    EXPECT_EQ(v.array[2].text, "\xef\xbf\xbd\xef\xbf\xbd");
    EXPECT_EQ(v.array[3].text, "\xef\xbf\xbd\xef\xbf\xbd");
    EXPECT_EQ(v.array[4].text, "t\tn\n");
}

// ---------------------------------------------------------------- addresses

TEST(TelemetryEndpoint, ReadsNamesIpv4AndBracketedIpv6) {
    const struct {
        const char* text;
        const char* host;
        int port;
    } cases[] = {{"robot-controller:5005", "robot-controller", 5005},
                 {"192.0.2.7:1", "192.0.2.7", 1},
                 {"[2001:db8::7]:65535", "2001:db8::7", 65535},
                 {"[ff02::1%eth0]:5005", "ff02::1%eth0", 5005},
                 {"239.255.0.1:9000", "239.255.0.1", 9000}};
    for (const auto& c : cases) {
        const auto e = telemetry::parse_endpoint(c.text);
        ASSERT_TRUE(e.ok()) << c.text << ": " << e.message();
        EXPECT_EQ(e->host, c.host);
        EXPECT_EQ(e->port, c.port);
    }
}

TEST(TelemetryEndpoint, BadAddressesSayWhatIsWrong) {
    const struct {
        const char* text;
        const char* says;
    } cases[] = {{"", "empty"},
                 {"robot", "no port"},
                 {"robot:", "no port after ':'"},
                 {":5005", "no host"},
                 {"robot:0", "port 0"},
                 {"robot:65536", "out of range"},
                 {"robot:50x5", "not a number"},
                 {"robot:-1", "not a number"},
                 {"2001:db8::7:5005", "needs brackets"},
                 {"[2001:db8::7:5005", "no ']'"},
                 {"[2001:db8::7]5005", "no ':port'"},
                 {"[]:5005", "no address"},
                 {"robot :5005", "white space"}};
    for (const auto& c : cases) {
        const auto e = telemetry::parse_endpoint(c.text);
        ASSERT_FALSE(e.ok()) << "'" << c.text << "' accepted";
        EXPECT_NE(e.message().find(c.says), std::string::npos) << "'" << c.text << "': " << e.message();
    }
}

TEST(TelemetryConfig, SectionIsOffByDefaultAndReadsDestinations) {
    const Config d = default_config();
    EXPECT_FALSE(d.telemetry.enabled);
    EXPECT_TRUE(d.telemetry.destinations.empty());
    auto c = parse_config(
        "[telemetry]\nenabled = true\nmulticast_ttl = 4\ndestinations = [\n  \"127.0.0.1:5005\",\n"
        "  \"[::1]:5006\",\n]\n",
        "t.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_TRUE(c->telemetry.enabled);
    EXPECT_EQ(c->telemetry.multicast_ttl, 4);
    ASSERT_EQ(c->telemetry.destinations.size(), 2u);
    EXPECT_EQ(c->telemetry.destinations[1].address, "[::1]:5006");
    // Where it was given, for the errors of start-up.
    EXPECT_EQ(c->telemetry.destinations[1].origin, "t.toml:6: key 'telemetry.destinations'");
}

TEST(TelemetryConfig, BadSectionsNameFileLineAndKey) {
    const struct {
        const char* text;
        const char* says;
    } cases[] = {
        {"[telemetry]\nenabled = true\ndestinations = [\"robot:0\"]\n",
         "t.toml:3: key 'telemetry.destinations': element 1: \"robot:0\": port 0"},
        {"[telemetry]\ndestinations = [\"a:1\",\n \"2001:db8::1:5005\"]\n",
         "t.toml:3: key 'telemetry.destinations': element 2: \"2001:db8::1:5005\": an IPv6 address needs brackets"},
        {"[telemetry]\ndestinations = \"robot:5005\"\n", "t.toml:2: key 'telemetry.destinations': expected an array"},
        {"[telemetry]\ndestinations = [5005]\n",
         "t.toml:2: key 'telemetry.destinations': element 1: expected a \"host:port\""},
        {"[telemetry]\nenabled = true\n", "t.toml:2: key 'telemetry.destinations': enabled = true needs"},
        {"[telemetry]\nmulticast_ttl = 256\n", "t.toml:2: key 'telemetry.multicast_ttl': must be in 0..255"},
        {"[telemetry]\nport = 5005\n", "t.toml:2: unknown key 'telemetry.port'"},
    };
    for (const auto& c : cases) {
        auto r = parse_config(c.text, "t.toml");
        ASSERT_FALSE(r.ok()) << c.text;
        EXPECT_NE(r.message().find(c.says), std::string::npos) << r.message();
    }
}

TEST(TelemetryConfig, AHostThatDoesNotResolveIsAnErrorNamingTheKey) {
    TelemetryParams p;
    p.enabled = true;
    p.destinations = {{"127.0.0.1:5005", "t.toml:3: key 'telemetry.destinations'"},
                      {"no-such-host.invalid:5005", "t.toml:4: key 'telemetry.destinations'"}};
    const auto r = telemetry::resolve_destinations(p);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("t.toml:4: key 'telemetry.destinations': \"no-such-host.invalid:5005\": host "
                               "'no-such-host.invalid' does not resolve"),
              std::string::npos)
        << r.message();
    const auto open = telemetry::UdpSender::open(p);
    ASSERT_FALSE(open.ok());
    EXPECT_EQ(open.message(), r.message());

    p.destinations.pop_back();
    const auto ok = telemetry::resolve_destinations(p);
    ASSERT_TRUE(ok.ok()) << ok.message();
    EXPECT_EQ(ok->at(0), "127.0.0.1:5005");
}

// ---------------------------------------------------------------- the sender

// A UDP socket bound to an ephemeral loopback port; receives without blocking.
class Receiver {
public:
    explicit Receiver(int family = AF_INET) {
        fd_ = ::socket(family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (fd_ < 0) return;
        sockaddr_storage a{};
        socklen_t len = 0;
        if (family == AF_INET) {
            auto* in = reinterpret_cast<sockaddr_in*>(&a);
            in->sin_family = AF_INET;
            in->sin_addr.s_addr = htonl(INADDR_LOOPBACK);
            len = sizeof *in;
        } else {
            auto* in6 = reinterpret_cast<sockaddr_in6*>(&a);
            in6->sin6_family = AF_INET6;
            in6->sin6_addr = in6addr_loopback;
            len = sizeof *in6;
        }
        const int big = 4 << 20;
        (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
        if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), len) != 0 ||
            ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
            ::close(fd_);
            fd_ = -1;
            return;
        }
        port_ = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&a)->sin_port
                                        : reinterpret_cast<sockaddr_in6*>(&a)->sin6_port);
    }
    ~Receiver() { close(); }
    void close() {
        if (fd_ >= 0) ::close(fd_);
        fd_ = -1;
    }
    bool ok() const { return fd_ >= 0; }
    int port() const { return port_; }
    // Every datagram waiting, then up to `wait_ms` for more.
    void receive(std::vector<std::string>& out, int wait_ms) {
        pollfd p{fd_, POLLIN, 0};
        while (::poll(&p, 1, wait_ms) > 0) {
            char buf[65536];
            const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
            if (n < 0) break;
            out.emplace_back(buf, static_cast<std::size_t>(n));
        }
    }

private:
    int fd_ = -1;
    int port_ = 0;
};

TEST(TelemetrySender, SendsToIpv4AndIpv6Loopback) {
    Receiver v4(AF_INET), v6(AF_INET6);
    ASSERT_TRUE(v4.ok());
    TelemetryParams p;
    p.enabled = true;
    p.destinations = {{"127.0.0.1:" + std::to_string(v4.port()), "test"}};
    if (v6.ok()) p.destinations.push_back({"[::1]:" + std::to_string(v6.port()), "test"});
    auto sender = telemetry::UdpSender::open(p);
    ASSERT_TRUE(sender.ok()) << sender.message();
    for (int i = 0; i < 3; ++i) {
        const std::string msg = "datagram " + std::to_string(i);
        EXPECT_EQ((*sender)->send(msg), p.destinations.size());
    }
    std::vector<std::string> got4, got6;
    v4.receive(got4, 300);
    EXPECT_EQ(got4, (std::vector<std::string>{"datagram 0", "datagram 1", "datagram 2"}));
    if (v6.ok()) {
        v6.receive(got6, 300);
        EXPECT_EQ(got6, got4);
    }
    EXPECT_EQ((*sender)->sent(), 3 * p.destinations.size());
    EXPECT_EQ((*sender)->dropped(), 0u);
    EXPECT_EQ((*sender)->errors(), 0u);
    EXPECT_EQ((*sender)->stats().at(0).resolved, "127.0.0.1:" + std::to_string(v4.port()));
    if (!v6.ok()) GTEST_SKIP() << "no IPv6 loopback here: only IPv4 checked";
}

TEST(TelemetrySender, AFullSocketBufferDropsAndCountsWithoutBlocking) {
    // Loopback UDP hands a datagram to the receiver at once (its send buffer never fills), so
    // the full buffer is a datagram socketpair whose reader does not read; the sender's end is
    // even a blocking socket: send() must not wait on it.
    int fds[2];
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0, fds), 0) << std::strerror(errno);
    auto sender = telemetry::UdpSender::adopt(fds[0], "socketpair");
    const std::string datagram(1000, 'x');
    constexpr int kSends = 2000;  // far more than the reader's queue holds
    std::size_t took = 0;
    for (int i = 0; i < kSends; ++i) took += sender->send(datagram);
    EXPECT_GT(sender->dropped(), 0u);
    EXPECT_EQ(sender->errors(), 0u);
    EXPECT_EQ(sender->sent(), took);
    EXPECT_EQ(sender->sent() + sender->dropped(), static_cast<std::uint64_t>(kSends));
    EXPECT_EQ(sender->stats().at(0).last_errno, EAGAIN);
    // What was counted as sent is what the reader has.
    std::uint64_t queued = 0;
    char buf[2048];
    while (::recv(fds[1], buf, sizeof buf, MSG_DONTWAIT) > 0) ++queued;
    EXPECT_EQ(queued, sender->sent());
    // Room again: the next one goes.
    EXPECT_EQ(sender->send(datagram), 1u);
    ::close(fds[1]);
}

TEST(TelemetrySender, ADestinationThatGoesAwayIsCountedNeverFatal) {
    Receiver gone;
    ASSERT_TRUE(gone.ok());
    TelemetryParams p;
    p.enabled = true;
    p.destinations = {{"127.0.0.1:" + std::to_string(gone.port()), "test"}};
    auto sender = telemetry::UdpSender::open(p);
    ASSERT_TRUE(sender.ok()) << sender.message();
    EXPECT_EQ((*sender)->send("while it listens"), 1u);
    gone.close();  // the port now answers with ICMP port unreachable
    constexpr int kSends = 20;
    for (int i = 0; i < kSends; ++i) {
        (void)(*sender)->send("nobody listens");
        std::this_thread::sleep_for(std::chrono::milliseconds(1));  // for the ICMP to come back
    }
    const telemetry::DestinationStats s = (*sender)->stats().at(0);
    EXPECT_GE(s.errors, 1u);
    EXPECT_EQ(s.last_errno, ECONNREFUSED);
    EXPECT_EQ(s.sent + s.errors + s.dropped, static_cast<std::uint64_t>(kSends + 1));
}

// ---------------------------------------------------------------- end to end: replay → loopback

// Runs TELEAID_BINARY with `args`, stdout and stderr into files; the pid, or -1.
pid_t spawn_teleaid(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
    std::vector<std::string> storage{TELEAID_BINARY};
    storage.insert(storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : storage) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    return rc == 0 ? pid : -1;
}

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        if (!line.empty()) lines.push_back(line);
    return lines;
}

class TelemetryCli : public ::testing::Test {
protected:
    void SetUp() override {
        char templ[] = "/tmp/teleaid_telemetry_XXXXXX";
        ASSERT_NE(::mkdtemp(templ), nullptr);
        dir_ = templ;
    }
    void TearDown() override {
        std::error_code ec;
        if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
    }
    std::string path(const std::string& name) const { return dir_ + "/" + name; }
    // Runs teleaid to its end; its exit status (-1 if it could not run).
    int run(const std::vector<std::string>& args, Receiver* receiver = nullptr,
            std::vector<std::string>* got = nullptr) {
        const pid_t pid = spawn_teleaid(args, path("stdout"), path("stderr"));
        if (pid < 0) return -1;
        int status = 0;
        for (;;) {
            if (receiver)
                receiver->receive(*got, 50);
            else
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
            const pid_t w = ::waitpid(pid, &status, WNOHANG);
            if (w == pid) break;
        }
        if (receiver) receiver->receive(*got, 200);  // what is still on its way
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::string err() const { return read_file(path("stderr")); }
    std::string dir_;
};

std::string config_path() { return std::string(TELEAID_SOURCE_DIR) + "/firmware-config/teleaid.toml"; }

TEST_F(TelemetryCli, EveryFrameOfAReplayArrivesOnceInOrderWithTheLogsNumbers) {
    Receiver receiver;
    ASSERT_TRUE(receiver.ok());
    constexpr int kFrames = 60;
    std::vector<std::string> got;
    const int status = run({"replay", "--config", config_path(), "--source", "synthetic", "--trajectory", "approach",
                            "--frames", std::to_string(kFrames), "--goal-to-approach", "--log", path("L.jsonl"),
                            "--telemetry", "127.0.0.1:" + std::to_string(receiver.port())},
                           &receiver, &got);
    ASSERT_EQ(status, 0) << err();
    EXPECT_NE(err().find(std::to_string(kFrames) + " sent, 0 dropped (socket buffer full), 0 errors"),
              std::string::npos)
        << err();
    const std::vector<std::string> log = lines_of(read_file(path("L.jsonl")));
    ASSERT_EQ(log.size(), static_cast<std::size_t>(kFrames));
    ASSERT_EQ(got.size(), static_cast<std::size_t>(kFrames)) << "every frame once";
    int found = 0, with_error = 0;
    for (int i = 0; i < kFrames; ++i) {
        SCOPED_TRACE("datagram " + std::to_string(i) + ": " + got[static_cast<std::size_t>(i)]);
        EXPECT_LT(got[static_cast<std::size_t>(i)].size(), kMaxDatagramBytes);
        const JsonValue d = parsed(got[static_cast<std::size_t>(i)]);
        const JsonValue l = parsed(log[static_cast<std::size_t>(i)]);
        EXPECT_EQ(d["v"].number, 1);
        EXPECT_EQ(d["seq"].number, i) << "in order, none twice";
        EXPECT_EQ(d["frame"].text, l["frame"].text);
        EXPECT_EQ(d["sequence"].text, l["sequence"].text);
        EXPECT_EQ(d["state"].text, l["state"].text);
        EXPECT_EQ(d["found"].boolean, l["found"].boolean);
        EXPECT_GT(d["capture_ns"].number, 0);
        EXPECT_GE(d["sent_ns"].number, d["capture_ns"].number);
        EXPECT_GT(d["sent_realtime_ns"].number, 1.5e18) << "CLOCK_REALTIME (after 2017)";
        EXPECT_EQ(d["goal"].text, "approach-goal");
        if (l["found"].boolean) {
            ++found;
            EXPECT_EQ(d["degraded"].boolean, l["degraded"].boolean);
            const JsonValue& rows = l["T_camera_target"];
            const JsonValue& flat = d["T_camera_target"];
            ASSERT_EQ(rows.array.size(), 4u);
            ASSERT_EQ(flat.array.size(), 16u);
            for (std::size_t r = 0; r < 4; ++r) {
                ASSERT_EQ(rows.array[r].array.size(), 4u);
                for (std::size_t c = 0; c < 4; ++c) {
                    // The same number, the same digits.
                    EXPECT_EQ(flat.array[4 * r + c].text, rows.array[r].array[c].text) << r << "," << c;
                    EXPECT_EQ(flat.array[4 * r + c].number, rows.array[r].array[c].number);
                }
            }
        } else {
            EXPECT_FALSE(d.has("T_camera_target"));
            EXPECT_FALSE(d["degraded"].boolean);
        }
        EXPECT_EQ(d.has("error"), l.has("error"));
        if (l.has("error")) {
            ++with_error;
            for (const char* k : {"x_mm", "y_mm", "z_mm", "pitch_deg", "yaw_deg", "roll_deg"}) {
                EXPECT_EQ(d["error"][k].text, l["error"][k].text) << k;
                EXPECT_EQ(d["error"][k].kind, JsonValue::Kind::number) << k;
            }
            EXPECT_EQ(d["within_tolerance"].boolean, l["error"]["within_tolerance"].boolean);
        }
    }
    // The approach is in view throughout: a pose and an error on (nearly) every frame.
    EXPECT_GE(found, kFrames - 2);
    EXPECT_EQ(with_error, found);
}

TEST_F(TelemetryCli, BadDestinationsAreErrorsAtCheckConfigAndAtStart) {
    {
        std::ofstream f(path("bad.toml"));
        f << "[telemetry]\nenabled = true\ndestinations = [\"no-such-host.invalid:5005\"]\n";
    }
    EXPECT_EQ(run({"check-config", path("bad.toml")}), 1);
    EXPECT_NE(err().find(path("bad.toml") + ":3: key 'telemetry.destinations': \"no-such-host.invalid:5005\": host "
                                            "'no-such-host.invalid' does not resolve"),
              std::string::npos)
        << err();
    {
        std::ofstream f(path("port0.toml"));
        f << "[telemetry]\ndestinations = [\"127.0.0.1:0\"]\n";
    }
    EXPECT_EQ(run({"check-config", path("port0.toml")}), 1);
    EXPECT_NE(err().find(":2: key 'telemetry.destinations': element 1: \"127.0.0.1:0\": port 0"), std::string::npos)
        << err();

    EXPECT_EQ(run({"replay", "--config", config_path(), "--source", "synthetic", "--frames", "2", "--log",
                   path("L.jsonl"), "--telemetry", "127.0.0.1"}),
              1);
    EXPECT_NE(err().find("--telemetry: \"127.0.0.1\": no port"), std::string::npos) << err();
    EXPECT_EQ(run({"run", "--config", path("bad.toml")}), 1);
    EXPECT_NE(err().find("does not resolve"), std::string::npos) << err();
}

// ---------------------------------------------------------------- the systemd drop-in

// Runs a shell command; its exit status and what it printed (stdout and stderr).
std::pair<int, std::string> shell(const std::string& command) {
    std::string out;
    std::FILE* p = ::popen((command + " 2>&1").c_str(), "r");
    if (!p) return {-1, ""};
    char buf[4096];
    while (const std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
    const int status = ::pclose(p);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

TEST_F(TelemetryCli, TheUnitHasNoNetworkAndTheDropInOpensOnlyUdpToTheDestinations) {
    const std::string unit = read_file(std::string(TELEAID_SOURCE_DIR) + "/systemd/teleaid.service");
    const std::string dropin = read_file(std::string(TELEAID_SOURCE_DIR) + "/systemd/teleaid-telemetry.conf.example");
    ASSERT_FALSE(unit.empty());
    ASSERT_FALSE(dropin.empty());
    // Telemetry off: the unit as tight as before.
    for (const char* line : {"\nPrivateNetwork=yes\n", "\nRestrictAddressFamilies=AF_UNIX\n", "\nIPAddressDeny=any\n"})
        EXPECT_NE(unit.find(line), std::string::npos) << line;
    // The drop-in: the host's network, the two IP families beside AF_UNIX, every address
    // refused but the allowed ones.
    for (const char* line : {"\nPrivateNetwork=no\n", "\nRestrictAddressFamilies=\n",
                             "\nRestrictAddressFamilies=AF_UNIX AF_INET AF_INET6\n", "\nIPAddressDeny=any\n",
                             "\nIPAddressAllow=192.0.2.10\n"})
        EXPECT_NE(dropin.find(line), std::string::npos) << line;
    EXPECT_EQ(dropin.find("AF_PACKET"), std::string::npos);
    EXPECT_EQ(dropin.find("AF_NETLINK"), std::string::npos) << "getaddrinfo without AI_ADDRCONFIG needs no netlink";

    if (shell("command -v systemd-analyze").first != 0) GTEST_SKIP() << "systemd-analyze not installed";
    // The unit with the drop-in's lines after its own (what systemd does with a drop-in), with
    // ExecStart naming the binary just built (verify checks it exists).
    std::string merged = unit;
    const std::string from = "ExecStart=/usr/bin/teleaid ";
    const auto at = merged.find(from);
    ASSERT_NE(at, std::string::npos);
    merged.replace(at, from.size(), std::string("ExecStart=") + TELEAID_BINARY + " ");
    merged += "\n" + dropin;
    std::ofstream(path("teleaid.service"), std::ios::binary) << merged;
    const auto [status, output] = shell("systemd-analyze verify " + path("teleaid.service"));
    EXPECT_EQ(status, 0) << output;
    EXPECT_EQ(output, "") << "verify printed warnings";
    const auto [sec_status, sec] =
        shell("systemd-analyze security --no-pager --offline=yes " + path("teleaid.service"));
    const auto level = sec.find("Overall exposure level for teleaid.service: ");
    ASSERT_NE(level, std::string::npos) << sec;
    const double exposure = std::strtod(sec.c_str() + level + 44, nullptr);
    RecordProperty("exposure_with_telemetry", std::to_string(exposure));
    EXPECT_LE(exposure, 2.0) << sec;  // the bar of the unit alone (tests/test_packaging.cpp)
}

}  // namespace
}  // namespace teleaid
