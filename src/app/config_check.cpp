#include "config_check.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "cmd_run_trials.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/devices/make_command_source.hpp"
#include "teleaid/display/file_framebuffer.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/pipeline/state_file.hpp"

namespace teleaid::app {
namespace {

// stat (lstat with follow = false); false when the path does not exist.
bool stat_path(const std::string& path, struct stat& st, bool follow = true) {
    return (follow ? ::stat(path.c_str(), &st) : ::lstat(path.c_str(), &st)) == 0;
}

std::string dir_of(const std::string& path) {
    const auto slash = path.rfind('/');
    if (slash == std::string::npos) return ".";
    return slash == 0 ? "/" : path.substr(0, slash);
}

// A device node named in the config: missing is fine (it is waited for), anything but a
// character device is not.
void check_device(const std::string& key, const std::string& path, std::vector<std::string>& out) {
    if (path.empty()) {
        out.push_back(key + ": empty: the device path is needed");
        return;
    }
    struct stat st {};
    if (stat_path(path, st) && !S_ISCHR(st.st_mode)) out.push_back(key + ": " + path + ": not a character device");
}

// [source] or [scene_source] (`section`), whose frames must be `width` × `height`.
void check_source(const SourceParams& s, const std::string& section, int width, int height, bool colour,
                  std::vector<std::string>& out) {
    switch (s.kind) {
        case SourceParams::Kind::synthetic:
            if (!trajectory_from_name(s.trajectory))
                out.push_back(section + ".trajectory: unknown trajectory \"" + s.trajectory + "\"");
            return;
        case SourceParams::Kind::v4l2: check_device(section + ".device", s.device, out); return;
        case SourceParams::Kind::y4m: {
            if (s.path.empty()) {
                out.push_back(section + ".path: kind = \"y4m\" needs " + section + ".path (the recording)");
                return;
            }
            auto reader = Y4mReader::open(s.path);
            if (!reader) {
                out.push_back(section + ".path: " + reader.message());
                return;
            }
            const Y4mHeader& h = (*reader)->header();
            if (h.width != width || h.height != height)
                out.push_back(section + ".path: " + s.path + ": frames are " + std::to_string(h.width) + "x" +
                              std::to_string(h.height) + ", the camera in the config is " + std::to_string(width) +
                              "x" + std::to_string(height));
            if (colour && !(*reader)->is_420_or_mono())
                out.push_back(section + ".path: " + s.path + ": colour space '" + h.colorspace +
                              "': the scene camera's recording must be 4:2:0 or mono");
            return;
        }
        case SourceParams::Kind::pgm_dir: {
            struct stat st {};
            if (s.path.empty())
                out.push_back(section + ".path: kind = \"pgm_dir\" needs " + section + ".path (the directory)");
            else if (!stat_path(s.path, st))
                out.push_back(section + ".path: " + s.path + ": " + std::strerror(errno));
            else if (!S_ISDIR(st.st_mode))
                out.push_back(section + ".path: " + s.path + ": not a directory (kind = \"pgm_dir\")");
            return;
        }
    }
}

void check_display(const Config& c, std::vector<std::string>& out) {
    const DisplayParams& d = c.display;
    if (d.kind == DisplayParams::Kind::fbdev) {
        check_device("display.device", d.device, out);
        return;
    }
    if (d.file.empty()) {
        out.push_back("display.file: empty: the framebuffer file is needed");
        return;
    }
    struct stat st {};
    if (!stat_path(d.file, st, false)) {
        // Created at start (its directory too); a parent that is a file cannot work.
        struct stat dir {};
        const std::string parent = dir_of(d.file);
        if (stat_path(parent, dir) && !S_ISDIR(dir.st_mode))
            out.push_back("display.file: " + d.file + ": " + parent + " is not a directory");
        return;
    }
    if (S_ISLNK(st.st_mode)) {
        out.push_back("display.file: " + d.file + ": is a symbolic link: refused as the framebuffer file");
        return;
    }
    if (!S_ISREG(st.st_mode)) {
        out.push_back("display.file: " + d.file + ": not a regular file");
        return;
    }
    const int fd = ::open(d.file.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    if (fd < 0) {
        out.push_back("display.file: " + d.file + ": " + std::strerror(errno));
        return;
    }
    if (!FileFramebuffer::is_ours(fd, static_cast<std::size_t>(st.st_size)))
        out.push_back("display.file: " + d.file +
                      ": exists and is not a teleaid framebuffer file: it would not be overwritten");
    ::close(fd);
}

}  // namespace

std::vector<std::string> check_startable(const Config& config) {
    std::vector<std::string> out;
    check_source(config.source, "source", config.camera.width, config.camera.height, false, out);
    check_display(config, out);
    return out;
}

std::vector<std::string> check_scene_source(const Config& config) {
    std::vector<std::string> out;
    const SceneSourceParams& p = config.scene_source;
    if (!p.enabled) return out;
    check_source(p.source, "scene_source", p.width, p.height, true, out);
    if (config.display.layout != DisplayParams::Layout::paper)
        out.push_back(
            "scene_source: the scene camera is shown only with display.layout = \"paper\" (it is not started)");
    return out;
}

std::vector<std::string> check_named_files(const Config& c) {
    std::vector<std::string> out;
    if (c.input.kind == InputParams::Kind::script) {
        // A script is parsed by the source itself; making it reads the file, opens no device.
        if (auto s = make_command_source(c.input); !s.ok()) out.push_back("[buttons]: " + s.message());
    }
    struct stat st {};
    const GoalStore store(c.goal, c.camera, c.target);
    if (!c.goal.file.empty() && stat_path(c.goal.file, st)) {
        if (auto g = store.load_goal(); !g.ok()) out.push_back(g.message());
    }
    if (!c.goal.directory.empty() && stat_path(c.goal.directory, st) && !S_ISDIR(st.st_mode))
        out.push_back("goal.directory: " + c.goal.directory + ": not a directory");
    if (!c.goal.state_file.empty() && stat_path(c.goal.state_file, st)) {
        OperatorState state = initial_operator_state(c);
        if (Result<void> r = load_state_file(c.goal.state_file, state); !r.ok()) out.push_back(r.message());
    }
    // The schedule read for the subject and the results so far (nothing is written).
    if (auto t = TrialSession::create(c, TrialRecorderParams::Clock::kCapture); !t.ok())
        out.push_back("[trials]: " + t.message());
    return out;
}

}  // namespace teleaid::app
