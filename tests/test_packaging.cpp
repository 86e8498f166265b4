// What is installed on the box: the systemd unit (systemd-analyze verify clean, security
// exposure <= 0.6), the udev rule, the sysusers file, the target file, and the Debian package
// built by CPack with every file where it belongs and the configs as conffiles.
// Tests needing a tool (systemd-analyze, cpack, dpkg-deb) skip where it is absent.
#include <fnmatch.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "teleaid/config/config.hpp"

#ifndef TELEAID_BINARY
#error "TELEAID_BINARY must be defined to the path of the teleaid executable"
#endif

namespace teleaid {
namespace {

namespace fs = std::filesystem;

const std::string kSource = TELEAID_SOURCE_DIR;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

struct RunResult {
    int status = -1;
    std::string output;  // stdout and stderr
};

// Runs a shell command (arguments already quoted), capturing its output.
RunResult run(const std::string& command) {
    RunResult r;
    FILE* p = ::popen((command + " 2>&1").c_str(), "r");
    if (!p) return r;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
    const int status = ::pclose(p);
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

bool have(const std::string& tool) { return run("command -v " + tool).status == 0; }

std::string quote(const std::string& s) {
    std::string q = "'";
    for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

class TempDir {
public:
    TempDir() {
        std::string templ = ::testing::TempDir() + "teleaid_pkg_XXXXXX";
        if (::mkdtemp(templ.data())) path_ = templ;
    }
    ~TempDir() {
        std::error_code ec;
        if (!path_.empty()) fs::remove_all(path_, ec);
    }
    const std::string& path() const { return path_; }

private:
    std::string path_;
};

// The unit's Key=Value lines in order (comments and sections left out).
std::vector<std::pair<std::string, std::string>> unit_entries(const std::string& text) {
    std::vector<std::pair<std::string, std::string>> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        if (line.empty() || line[0] == '#' || line[0] == ';' || line[0] == '[') continue;
        const auto eq = line.find('=');
        if (eq != std::string::npos) out.emplace_back(line.substr(0, eq), line.substr(eq + 1));
    }
    return out;
}

std::string unit_value(const std::string& text, const std::string& key) {
    std::string value;
    for (const auto& [k, v] : unit_entries(text))
        if (k == key) value = v;
    return value;
}

// A copy of the unit whose ExecStart names the binary just built (verify checks it exists).
std::string unit_with_built_binary(const TempDir& dir) {
    std::string unit = read_text(kSource + "/systemd/teleaid.service");
    const std::string from = "ExecStart=/usr/bin/teleaid ";
    const auto at = unit.find(from);
    if (at == std::string::npos) return {};
    unit.replace(at, from.size(), std::string("ExecStart=") + TELEAID_BINARY + " ");
    const std::string path = dir.path() + "/teleaid.service";
    std::ofstream(path, std::ios::binary) << unit;
    return path;
}

// ---------------------------------------------------------------- the unit

TEST(SystemdUnit, SaysWhatTheServiceNeeds) {
    const std::string unit = read_text(kSource + "/systemd/teleaid.service");
    ASSERT_FALSE(unit.empty());
    EXPECT_EQ(unit_value(unit, "Type"), "notify");
    EXPECT_EQ(unit_value(unit, "NotifyAccess"), "main");
    EXPECT_EQ(unit_value(unit, "ExecStart"), "/usr/bin/teleaid run --config /etc/teleaid/teleaid.toml");
    EXPECT_EQ(unit_value(unit, "ExecReload"), "/bin/kill -HUP $MAINPID");
    EXPECT_EQ(unit_value(unit, "Restart"), "on-failure");
    EXPECT_EQ(unit_value(unit, "WatchdogSec"), "2s");
    EXPECT_EQ(unit_value(unit, "CPUSchedulingPolicy"), "fifo");
    EXPECT_FALSE(unit_value(unit, "CPUSchedulingPriority").empty());
    EXPECT_FALSE(unit_value(unit, "LimitRTPRIO").empty());
    EXPECT_FALSE(unit_value(unit, "LimitMEMLOCK").empty());
    EXPECT_EQ(unit_value(unit, "User"), "teleaid");
    EXPECT_EQ(unit_value(unit, "DevicePolicy"), "closed");
    std::set<std::string> allowed;
    for (const auto& [k, v] : unit_entries(unit))
        if (k == "DeviceAllow") allowed.insert(v);
    // The nodes the box's config names, and nothing else (issue 16).
    EXPECT_EQ(allowed, (std::set<std::string>{"/dev/video0 rw", "/dev/fb0 rw", "/dev/gpiochip0 rw"}));
    const std::string box = read_text(kSource + "/firmware-config/box.toml");
    EXPECT_NE(box.find("device = \"/dev/video0\""), std::string::npos)
        << "box.toml's camera is not the unit's DeviceAllow";
    EXPECT_NE(box.find("device = \"/dev/fb0\""), std::string::npos)
        << "box.toml's screen is not the unit's DeviceAllow";
    EXPECT_NE(box.find("chip = \"gpiochip0\""), std::string::npos)
        << "box.toml's GPIO chip is not the unit's DeviceAllow";
    // A start that hangs is ended (not "infinity"), and the service's limits are finite.
    const std::string start_timeout = unit_value(unit, "TimeoutStartSec");
    EXPECT_FALSE(start_timeout.empty());
    EXPECT_NE(start_timeout, "infinity");
    EXPECT_EQ(unit_value(unit, "UMask"), "0077");
    EXPECT_FALSE(unit_value(unit, "TasksMax").empty());
    EXPECT_FALSE(unit_value(unit, "MemoryMax").empty());
    // Of @resources only what the pipeline's threads call (SCHED_FIFO priorities, CPU pinning).
    std::vector<std::string> filters;
    for (const auto& [k, v] : unit_entries(unit))
        if (k == "SystemCallFilter") filters.push_back(v);
    EXPECT_EQ(filters, (std::vector<std::string>{"@system-service", "~@privileged @resources",
                                                 "sched_setscheduler sched_setaffinity"}));
    EXPECT_EQ(unit_value(unit, "StateDirectory"), "teleaid") << "goals and settings in /var/lib/teleaid";
    // The box's metrics file lives in the runtime directory the unit makes, open to node-exporter.
    EXPECT_EQ(unit_value(unit, "RuntimeDirectory"), "teleaid");
    EXPECT_EQ(unit_value(unit, "RuntimeDirectoryMode"), "0755");
    EXPECT_NE(box.find("metrics_file = \"/run/teleaid/teleaid.prom\""), std::string::npos);
}

TEST(SystemdUnit, VerifiesClean) {
    if (!have("systemd-analyze")) GTEST_SKIP() << "systemd-analyze not installed";
    TempDir dir;
    const std::string path = unit_with_built_binary(dir);
    ASSERT_FALSE(path.empty()) << "ExecStart=/usr/bin/teleaid not found in the unit";
    const RunResult r = run("systemd-analyze verify " + quote(path));
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(r.output, "") << "verify printed warnings";
}

TEST(SystemdUnit, SecurityExposureAtMostZeroPointSix) {
    if (!have("systemd-analyze")) GTEST_SKIP() << "systemd-analyze not installed";
    TempDir dir;
    const std::string path = unit_with_built_binary(dir);
    const RunResult r = run("systemd-analyze security --no-pager --offline=yes " + quote(path));
    std::smatch m;
    ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(Overall exposure level for teleaid\.service: ([0-9.]+))")))
        << r.output;
    const double exposure = std::stod(m[1]);
    RecordProperty("exposure", m[1].str());
    EXPECT_LE(exposure, 0.6) << r.output;
}

// ---------------------------------------------------------------- udev rule and sysusers

// A udev rule line: comma-separated KEY[{attr}] OP "value"; match keys with == or !=,
// assignments with =, +=, -= or :=. Returns "" or what is wrong.
struct UdevToken {
    std::string key, op, value;
};
std::string parse_udev_rule(const std::string& line, std::vector<UdevToken>& tokens) {
    static const std::set<std::string> kMatch = {
        "ACTION", "DEVPATH", "KERNEL", "KERNELS", "NAME", "SYMLINK", "SUBSYSTEM", "SUBSYSTEMS", "DRIVER",  "DRIVERS",
        "ATTR",   "ATTRS",   "SYSCTL", "TAG",     "TAGS", "ENV",     "CONST",     "TEST",       "PROGRAM", "RESULT"};
    static const std::set<std::string> kAssign = {"NAME",     "SYMLINK", "OWNER",  "GROUP",  "MODE",
                                                  "SECLABEL", "ATTR",    "SYSCTL", "ENV",    "TAG",
                                                  "RUN",      "LABEL",   "GOTO",   "IMPORT", "OPTIONS"};
    std::size_t i = 0;
    const auto skip_space = [&] {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    };
    while (true) {
        skip_space();
        if (i >= line.size()) break;
        UdevToken t;
        while (i < line.size() && (std::isupper(static_cast<unsigned char>(line[i])) || line[i] == '_'))
            t.key += line[i++];
        if (i < line.size() && line[i] == '{') {
            const auto close = line.find('}', i);
            if (close == std::string::npos) return "unclosed '{' after " + t.key;
            i = close + 1;
        }
        if (t.key.empty()) return "expected a key at column " + std::to_string(i + 1);
        for (const char* op : {"==", "!=", "+=", "-=", ":=", "="})
            if (line.compare(i, std::strlen(op), op) == 0) {
                t.op = op;
                break;
            }
        if (t.op.empty()) return "expected an operator after " + t.key;
        i += t.op.size();
        if (i >= line.size() || line[i] != '"') return "expected a double-quoted value for " + t.key;
        const auto end = line.find('"', i + 1);
        if (end == std::string::npos) return "unclosed quote in the value of " + t.key;
        t.value = line.substr(i + 1, end - i - 1);
        i = end + 1;
        const bool is_match = t.op == "==" || t.op == "!=";
        if (is_match ? !kMatch.count(t.key) : !kAssign.count(t.key))
            return "'" + t.key + t.op + "' is not a udev " + (is_match ? "match" : "assignment");
        tokens.push_back(t);
        skip_space();
        if (i >= line.size()) break;
        if (line[i] != ',') return "expected ',' after " + t.key;
        ++i;
    }
    return tokens.empty() ? "empty rule" : "";
}

TEST(UdevRule, ParsesAndGivesGpioChipsToTheGpioGroup) {
    const std::string text = read_text(kSource + "/systemd/60-teleaid-gpio.rules");
    ASSERT_FALSE(text.empty());
    std::istringstream in(text);
    int rules = 0, line_no = 0;
    bool gives_gpio = false;
    for (std::string line; std::getline(in, line);) {
        ++line_no;
        if (line.empty() || line[0] == '#') continue;
        std::vector<UdevToken> tokens;
        const std::string problem = parse_udev_rule(line, tokens);
        ASSERT_EQ(problem, "") << "60-teleaid-gpio.rules:" << line_no << ": " << line;
        ++rules;
        std::string subsystem, kernel, group, mode;
        for (const auto& t : tokens) {
            if (t.key == "SUBSYSTEM" && t.op == "==") subsystem = t.value;
            if (t.key == "KERNEL" && t.op == "==") kernel = t.value;
            if (t.key == "GROUP") group = t.value;
            if (t.key == "MODE") mode = t.value;
        }
        if (!mode.empty()) {
            EXPECT_TRUE(std::regex_match(mode, std::regex("0[0-7]{3}"))) << mode;
        }
        if (subsystem == "gpio" && group == "gpio") {
            gives_gpio = true;
            EXPECT_EQ(::fnmatch(kernel.c_str(), "gpiochip0", 0), 0) << kernel;
            EXPECT_EQ(::fnmatch(kernel.c_str(), "gpiochip12", 0), 0) << kernel;
            EXPECT_NE(::fnmatch(kernel.c_str(), "gpio17", 0), 0) << "sysfs GPIO lines are no chips";
            EXPECT_EQ(mode, "0660");
        }
    }
    EXPECT_EQ(rules, 1);
    EXPECT_TRUE(gives_gpio);
    std::vector<UdevToken> t;
    EXPECT_NE(parse_udev_rule("SUBSYSTEM==\"gpio\" GROUP=\"gpio\"", t), "") << "the checker itself must catch errors";
    t.clear();
    EXPECT_NE(parse_udev_rule("SUBSYSTEM=\"gpio\", GROUP==\"gpio\"", t), "");
}

TEST(Sysusers, CreatesTheUserInTheDeviceGroups) {
    const std::string text = read_text(kSource + "/systemd/teleaid.sysusers");
    EXPECT_TRUE(contains(text, "\nm teleaid video\n"));
    EXPECT_TRUE(contains(text, "\nm teleaid gpio\n"));
    if (!have("systemd-sysusers")) GTEST_SKIP() << "systemd-sysusers not installed";
    TempDir root;
    const RunResult r = run("systemd-sysusers --dry-run --root=" + quote(root.path()) + " " +
                            quote(kSource + "/systemd/teleaid.sysusers"));
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "Creating user 'teleaid'")) << r.output;
    EXPECT_TRUE(contains(r.output, "Creating group 'gpio'")) << r.output;
}

TEST(TargetFile, IsAConfigWithTheDefaultTarget) {
    auto c = load_config(kSource + "/firmware-config/target.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    const TargetModel d = default_config().target;
    EXPECT_EQ(c->target.ring_outer_diameter_mm, d.ring_outer_diameter_mm);
    EXPECT_EQ(c->target.ring_inner_diameter_mm, d.ring_inner_diameter_mm);
    for (int i = 0; i < kTargetPoints; ++i) EXPECT_EQ(c->target.points_mm[i], d.points_mm[i]) << "P" << i + 1;
}

// ---------------------------------------------------------------- the Debian package

TEST(DebianPackage, InstallsEveryFileWhereItBelongsWithConffiles) {
    for (const char* tool : {"cpack", "dpkg-deb", "dpkg"})
        if (!have(tool)) GTEST_SKIP() << tool << " not installed";
    const std::string build = fs::path(TELEAID_BINARY).parent_path().string();
    if (!fs::exists(build + "/CPackConfig.cmake")) GTEST_SKIP() << "no CPackConfig.cmake in " << build;
    TempDir scratch;
    ASSERT_FALSE(scratch.path().empty());
    const RunResult pack =
        run("cd " + quote(build) + " && cpack -G DEB --config CPackConfig.cmake -B " + quote(scratch.path()));
    ASSERT_EQ(pack.status, 0) << pack.output;

    // A cross build packages for its target (TELEAID_DEB_ARCH, e.g. arm64); a native one for
    // the machine's own architecture.
    const std::string arch = [] {
        if (std::string cross = TELEAID_DEB_ARCH; !cross.empty()) return cross;
        std::string a = run("dpkg --print-architecture").output;
        while (!a.empty() && (a.back() == '\n' || a.back() == ' ')) a.pop_back();
        return a;
    }();
    std::string deb;
    for (const auto& e : fs::directory_iterator(scratch.path()))
        if (e.path().extension() == ".deb") deb = e.path().string();
    ASSERT_FALSE(deb.empty()) << pack.output;
    EXPECT_TRUE(std::regex_match(fs::path(deb).filename().string(),
                                 std::regex("teleaid_[0-9]+\\.[0-9]+\\.[0-9]+_" + arch + "\\.deb")))
        << deb;

    const std::string root = scratch.path() + "/root";
    const RunResult x = run("dpkg-deb -x " + quote(deb) + " " + quote(root));
    ASSERT_EQ(x.status, 0) << x.output;
    for (const char* f : {"/usr/bin/teleaid", "/etc/teleaid/teleaid.toml", "/lib/systemd/system/teleaid.service",
                          "/lib/udev/rules.d/60-teleaid-gpio.rules", "/usr/lib/sysusers.d/teleaid.conf",
                          "/usr/share/doc/teleaid/copyright", "/usr/share/doc/teleaid/changelog.gz",
                          "/usr/share/doc/teleaid/examples/target.toml", "/usr/share/man/man1/teleaid.1.gz",
                          "/usr/share/bash-completion/completions/teleaid"})
        EXPECT_TRUE(fs::is_regular_file(root + f)) << f << " missing from the package";
    // Nothing reads a separate target file: the target is teleaid.toml's [target] table.
    EXPECT_FALSE(fs::exists(root + "/etc/teleaid/target.toml"));
    EXPECT_FALSE(fs::exists(root + "/usr/local")) << "the package's prefix is /usr";
    EXPECT_EQ(::access((root + "/usr/bin/teleaid").c_str(), X_OK), 0);
    EXPECT_EQ(read_text(root + "/etc/teleaid/teleaid.toml"), read_text(kSource + "/firmware-config/box.toml"));
    const std::string unit = read_text(root + "/lib/systemd/system/teleaid.service");
    EXPECT_EQ(unit_value(unit, "ExecStart"), "/usr/bin/teleaid run --config /etc/teleaid/teleaid.toml");

    // The unit is written at install time for that install's prefix: a /usr/local install names
    // /usr/local/bin, while the package (above) says /usr/bin whatever the cache holds.
    const std::string local_root = scratch.path() + "/local";
    const RunResult local =
        run("DESTDIR=" + quote(local_root) + " cmake --install " + quote(build) + " --prefix /usr/local");
    ASSERT_EQ(local.status, 0) << local.output;
    EXPECT_EQ(unit_value(read_text(local_root + "/lib/systemd/system/teleaid.service"), "ExecStart"),
              "/usr/local/bin/teleaid run --config /etc/teleaid/teleaid.toml");
    EXPECT_TRUE(fs::is_regular_file(local_root + "/usr/local/bin/teleaid"));

    const RunResult conffiles = run("dpkg-deb -I " + quote(deb) + " conffiles");
    ASSERT_EQ(conffiles.status, 0) << conffiles.output;
    EXPECT_TRUE(contains(conffiles.output, "/etc/teleaid/teleaid.toml\n")) << conffiles.output;
    EXPECT_FALSE(contains(conffiles.output, "target.toml")) << conffiles.output;
    const RunResult info = run("dpkg-deb -I " + quote(deb));
    EXPECT_TRUE(contains(info.output, "Package: teleaid")) << info.output;
    EXPECT_TRUE(contains(info.output, "Architecture: " + arch + "\n")) << info.output;
    // dpkg-shlibdeps turned the binary's libraries into dependencies, systemd added by hand.
    EXPECT_TRUE(std::regex_search(info.output, std::regex("Depends:.*libc6"))) << info.output;
    EXPECT_TRUE(std::regex_search(info.output, std::regex("Depends:.*systemd"))) << info.output;
    if (run("ldd " + quote(TELEAID_BINARY) + " | grep -q libgpiod").status == 0) {
        EXPECT_TRUE(std::regex_search(info.output, std::regex("Depends:.*libgpiod"))) << info.output;
    }
    EXPECT_TRUE(contains(info.output, "\n  computes its pose")) << "a multi-line description" << info.output;
    const RunResult postinst = run("dpkg-deb -I " + quote(deb) + " postinst");
    EXPECT_TRUE(contains(postinst.output, "systemd-sysusers /usr/lib/sysusers.d/teleaid.conf")) << postinst.output;
    EXPECT_TRUE(contains(postinst.output, "udevadm trigger")) << postinst.output;
    // Debian's own way with units: the admin's enable/disable choice survives upgrades, an
    // upgrade restarts a running service, removal stops it first, purge forgets it.
    EXPECT_TRUE(contains(postinst.output, "deb-systemd-helper --quiet was-enabled 'teleaid.service'"))
        << postinst.output;
    EXPECT_TRUE(contains(postinst.output, "deb-systemd-invoke try-restart 'teleaid.service'")) << postinst.output;
    const RunResult prerm = run("dpkg-deb -I " + quote(deb) + " prerm");
    EXPECT_TRUE(contains(prerm.output, "deb-systemd-invoke stop 'teleaid.service'")) << prerm.output;
    const RunResult postrm = run("dpkg-deb -I " + quote(deb) + " postrm");
    EXPECT_TRUE(contains(postrm.output, "deb-systemd-helper purge 'teleaid.service'")) << postrm.output;
    EXPECT_TRUE(contains(postrm.output, "rm -rf /var/lib/teleaid")) << postrm.output;
    EXPECT_TRUE(std::regex_search(info.output, std::regex("Depends:.*init-system-helpers"))) << info.output;
    // The unit's ExecReload=/bin/kill comes from procps.
    EXPECT_TRUE(std::regex_search(info.output, std::regex("Depends:.*procps"))) << info.output;
    // Debian's own checker: no error and no warning (the overrides carry their reasons).
    if (have("lintian")) {
        const RunResult lint = run("lintian --fail-on error,warning " + quote(deb));
        EXPECT_EQ(lint.status, 0) << lint.output;
    }
    const RunResult listing = run("dpkg-deb -c " + quote(deb));
    EXPECT_TRUE(std::regex_search(listing.output, std::regex(R"(-rwxr-xr-x root/root .* \./usr/bin/teleaid)")))
        << listing.output;
}

}  // namespace
}  // namespace teleaid
