#include "teleaid/goal/goal_file.hpp"

#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <optional>

#include <toml++/toml.h>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid {
namespace {

std::string num(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    std::string s = buf;
    // Keep it a TOML float (a bare "1" would read back as an integer; both parse, but be plain).
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

// A TOML basic string: the name and time come back from a file, so they may hold quotes,
// backslashes or control characters (the parser has already checked the UTF-8).
std::string toml_string(const std::string& v) {
    std::string s = "\"";
    for (const char c : v) {
        const auto u = static_cast<unsigned char>(c);
        if (c == '"' || c == '\\') {
            s += '\\';
            s += c;
        } else if (u < 0x20 || u == 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04X", static_cast<unsigned>(u));
            s += buf;
        } else {
            s += c;
        }
    }
    return s + "\"";
}

std::string short_num(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

// Collects the first error with "FILE:LINE: key 'k': what".
struct GoalReader {
    const std::string& file;
    std::optional<Error> error;

    bool failed() const { return error.has_value(); }
    void fail(int line, const std::string& key, const std::string& what) {
        if (error) return;
        error = make_error(file + ":" + std::to_string(line) + ": key '" + key + "': " + what);
    }

    const toml::node* require(const toml::table& t, int table_line, const std::string& prefix, const char* key) {
        const toml::node* n = t.get(key);
        if (!n) fail(table_line, prefix + key, "missing");
        return n;
    }

    void number(const toml::table& t, int table_line, const std::string& prefix, const char* key, double& out) {
        if (failed()) return;
        const toml::node* n = require(t, table_line, prefix, key);
        if (!n) return;
        const auto v = n->value<double>();
        if (!n->is_number() || !v || !std::isfinite(*v)) {
            fail(line_of(*n), prefix + key, "expected a finite number");
            return;
        }
        out = *v;
    }

    void integer(const toml::table& t, int table_line, const std::string& prefix, const char* key, int& out) {
        if (failed()) return;
        const toml::node* n = require(t, table_line, prefix, key);
        if (!n) return;
        const auto* i = n->as_integer();
        if (!i || i->get() < 1 || i->get() > 65535) {
            fail(line_of(*n), prefix + key, "expected an integer in 1..65535");
            return;
        }
        out = static_cast<int>(i->get());
    }

    void numbers(const toml::node& n, const std::string& key, double* out, std::size_t count) {
        if (failed()) return;
        const auto* arr = n.as_array();
        if (!arr || arr->size() != count) {
            fail(line_of(n), key, "expected an array of " + std::to_string(count) + " numbers");
            return;
        }
        for (std::size_t i = 0; i < count; ++i) {
            const auto v = (*arr)[i].value<double>();
            if (!(*arr)[i].is_number() || !v || !std::isfinite(*v)) {
                fail(line_of((*arr)[i]), key, "element " + std::to_string(i + 1) + ": expected a finite number");
                return;
            }
            out[i] = *v;
        }
    }

    void string(const toml::table& t, const char* key, std::string& out) {
        if (failed()) return;
        const toml::node* n = require(t, 1, "", key);
        if (!n) return;
        const auto* s = n->as_string();
        if (!s) {
            fail(line_of(*n), key, "expected a string");
            return;
        }
        out = s->get();
    }

    const toml::table* table(const toml::table& root, const char* key) {
        if (failed()) return nullptr;
        const toml::node* n = root.get(key);
        if (!n || !n->is_table()) {
            fail(n ? line_of(*n) : 1, key,
                 n ? "expected a table" : "missing: the goal must say its " + std::string(key));
            return nullptr;
        }
        return n->as_table();
    }
};

// Keys of a [camera] or [target] table that are not in `known` are refused (a typo would
// otherwise leave a value silently at its default).
void refuse_unknown(GoalReader& r, const toml::table& t, const char* prefix, std::initializer_list<const char*> known) {
    for (auto&& [key, node] : t) {
        bool ok = false;
        for (const char* k : known) ok = ok || key.str() == k;
        if (!ok) r.fail(line_of(node), std::string(prefix) + std::string(key.str()), "unknown key in a goal file");
    }
}

void read_camera(GoalReader& r, const toml::table& t, int line, CameraModel& cam) {
    refuse_unknown(r, t, "camera.", {"width", "height", "fx", "fy", "cx", "cy", "distortion"});
    if (r.failed()) return;
    r.integer(t, line, "camera.", "width", cam.width);
    r.integer(t, line, "camera.", "height", cam.height);
    r.number(t, line, "camera.", "fx", cam.fx);
    r.number(t, line, "camera.", "fy", cam.fy);
    r.number(t, line, "camera.", "cx", cam.cx);
    r.number(t, line, "camera.", "cy", cam.cy);
    if (r.failed()) return;
    if (const toml::node* n = r.require(t, line, "camera.", "distortion"))
        r.numbers(*n, "camera.distortion", cam.distortion.data(), cam.distortion.size());
}

void read_target(GoalReader& r, const toml::table& t, int line, TargetModel& target) {
    refuse_unknown(r, t, "target.", {"ring_outer_diameter_mm", "ring_inner_diameter_mm", "points_mm"});
    if (r.failed()) return;
    r.number(t, line, "target.", "ring_outer_diameter_mm", target.ring_outer_diameter_mm);
    r.number(t, line, "target.", "ring_inner_diameter_mm", target.ring_inner_diameter_mm);
    if (r.failed()) return;
    const toml::node* n = r.require(t, line, "target.", "points_mm");
    if (!n) return;
    const auto* arr = n->as_array();
    if (!arr || arr->size() != static_cast<std::size_t>(kTargetPoints)) {
        r.fail(line_of(*n), "target.points_mm", "expected 5 points [x, y, z]");
        return;
    }
    for (int i = 0; i < kTargetPoints && !r.failed(); ++i) {
        double xyz[3] = {};
        r.numbers((*arr)[static_cast<std::size_t>(i)], "target.points_mm", xyz, 3);
        target.points_mm[static_cast<std::size_t>(i)] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
    }
}

bool same(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max({1.0, std::abs(a), std::abs(b)}); }

}  // namespace

std::string iso_time_utc(std::time_t when) {
    std::tm tm{};
    gmtime_r(&when, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

bool valid_goal_name(const std::string& name) {
    if (name.empty() || name.size() > 100 || name[0] == '.') return false;
    for (const char c : name)
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
              c == '.'))
            return false;
    return true;
}

Goal make_goal(const Transform& T_camera_target, const CameraModel& camera, const TargetModel& target,
               std::time_t when) {
    std::tm tm{};
    gmtime_r(&when, &tm);
    char name[40];
    std::strftime(name, sizeof name, "goal-%Y%m%d-%H%M%S", &tm);
    return Goal{name, iso_time_utc(when), camera, target, T_camera_target};
}

std::string goal_to_toml(const Goal& g) {
    std::string s;
    s += "# teleaid goal: the pose of the target in the camera frame at the goal position, and the\n"
         "# camera and target it was taken with (it is refused with any other).\n";
    s += "teleaid_goal = 1\n";
    s += "name = " + toml_string(g.name) + "\n";
    s += "time = " + toml_string(g.time) + "\n";
    s += "# 4x4, row-major, mm: maps target coordinates into camera coordinates.\n";
    s += "T_camera_target = [\n";
    const Eigen::Matrix4d m = g.T_camera_target.matrix();
    for (int r = 0; r < 4; ++r) {
        s += "    [";
        for (int c = 0; c < 4; ++c) s += (c ? ", " : "") + num(m(r, c));
        s += "],\n";
    }
    s += "]\n\n[camera]\n";
    s += "width = " + std::to_string(g.camera.width) + "\n";
    s += "height = " + std::to_string(g.camera.height) + "\n";
    s += "fx = " + num(g.camera.fx) + "\nfy = " + num(g.camera.fy) + "\n";
    s += "cx = " + num(g.camera.cx) + "\ncy = " + num(g.camera.cy) + "\n";
    s += "distortion = [";
    for (std::size_t i = 0; i < g.camera.distortion.size(); ++i) s += (i ? ", " : "") + num(g.camera.distortion[i]);
    s += "]\n\n[target]\n";
    s += "ring_outer_diameter_mm = " + num(g.target.ring_outer_diameter_mm) + "\n";
    s += "ring_inner_diameter_mm = " + num(g.target.ring_inner_diameter_mm) + "\n";
    s += "points_mm = [\n";
    for (const auto& p : g.target.points_mm) s += "    [" + num(p.x()) + ", " + num(p.y()) + ", " + num(p.z()) + "],\n";
    s += "]\n";
    return s;
}

Result<Goal> parse_goal(const std::string& text, const std::string& file) {
    toml::table root;
    try {
        root = toml::parse(text, file);
    } catch (const toml::parse_error& e) {
        return make_error(file + ":" + std::to_string(e.source().begin.line) +
                          ": not a valid goal file: " + std::string(e.description()));
    }
    GoalReader r{file, std::nullopt};
    for (auto&& [key, node] : root) {
        const std::string k(key.str());
        if (k != "teleaid_goal" && k != "name" && k != "time" && k != "T_camera_target" && k != "camera" &&
            k != "target")
            r.fail(line_of(node), k, "unknown key in a goal file");
    }
    const toml::node* version = root.get("teleaid_goal");
    if (!r.failed() && (!version || version->value<long long>() != 1))
        r.fail(version ? line_of(*version) : 1, "teleaid_goal",
               version ? "unknown goal format version (this teleaid reads 1)" : "missing: not a teleaid goal file");
    Goal g;
    r.string(root, "name", g.name);
    if (!r.failed() && !valid_goal_name(g.name))
        r.fail(line_of(*root.get("name")), "name", "must be letters, digits, '-', '_' or '.', got \"" + g.name + "\"");
    r.string(root, "time", g.time);
    if (!r.failed()) {
        const toml::node* n = r.require(root, 1, "", "T_camera_target");
        const auto* rows = n ? n->as_array() : nullptr;
        if (n && (!rows || rows->size() != 4)) r.fail(line_of(*n), "T_camera_target", "expected 4 rows of 4 numbers");
        Eigen::Matrix4d m;
        for (std::size_t row = 0; rows && row < 4 && !r.failed(); ++row) {
            double v[4] = {};
            r.numbers((*rows)[row], "T_camera_target", v, 4);
            for (int c = 0; c < 4; ++c) m(static_cast<int>(row), c) = v[c];
        }
        if (!r.failed()) {
            const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
            if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0)
                r.fail(line_of(*n), "T_camera_target", "the rotation part is not a rotation (not orthonormal)");
            else if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 0)
                r.fail(line_of((*rows)[3]), "T_camera_target", "the last row must be [0, 0, 0, 1]");
            g.T_camera_target.matrix() = m;
        }
    }
    if (const toml::table* cam = r.table(root, "camera")) read_camera(r, *cam, line_of(*root.get("camera")), g.camera);
    if (const toml::table* t = r.table(root, "target")) read_target(r, *t, line_of(*root.get("target")), g.target);
    if (r.failed()) return *r.error;
    return g;
}

Result<Goal> parse_goal_for(const std::string& text, const std::string& file, const CameraModel& camera,
                            const TargetModel& target) {
    auto parsed = parse_goal(text, file);
    if (!parsed) return parsed.error();
    const Goal& g = parsed.value();
    // Lines for the message: the key's own line in the goal file where it can be found.
    toml::table root;
    try {
        root = toml::parse(text, file);
    } catch (const toml::parse_error&) {}
    const auto at = [&](const char* section, const char* key) {
        const toml::node* n = root.at_path(std::string(section) + "." + key).node();
        return file + ":" + std::to_string(n ? line_of(*n) : 1) + ": ";
    };
    const auto differs = [&](const char* section, const char* key, const std::string& goal_v,
                             const std::string& config_v) -> Error {
        return make_error(at(section, key) + section + "." + key + " = " + goal_v + " in the goal, " + config_v +
                          " in the config: the goal was taken with another " + section + "; goal not used");
    };
    const CameraModel& c = g.camera;
    if (c.width != camera.width)
        return differs("camera", "width", std::to_string(c.width), std::to_string(camera.width));
    if (c.height != camera.height)
        return differs("camera", "height", std::to_string(c.height), std::to_string(camera.height));
    const std::pair<const char*, std::pair<double, double>> fields[] = {
        {"fx", {c.fx, camera.fx}}, {"fy", {c.fy, camera.fy}}, {"cx", {c.cx, camera.cx}}, {"cy", {c.cy, camera.cy}}};
    for (const auto& [key, v] : fields)
        if (!same(v.first, v.second)) return differs("camera", key, short_num(v.first), short_num(v.second));
    for (std::size_t i = 0; i < c.distortion.size(); ++i)
        if (!same(c.distortion[i], camera.distortion[i]))
            return differs("camera", "distortion", "[" + std::to_string(i + 1) + "] " + short_num(c.distortion[i]),
                           short_num(camera.distortion[i]));
    if (!same(g.target.ring_outer_diameter_mm, target.ring_outer_diameter_mm))
        return differs("target", "ring_outer_diameter_mm", short_num(g.target.ring_outer_diameter_mm),
                       short_num(target.ring_outer_diameter_mm));
    if (!same(g.target.ring_inner_diameter_mm, target.ring_inner_diameter_mm))
        return differs("target", "ring_inner_diameter_mm", short_num(g.target.ring_inner_diameter_mm),
                       short_num(target.ring_inner_diameter_mm));
    for (int i = 0; i < kTargetPoints; ++i) {
        const auto& a = g.target.points_mm[static_cast<std::size_t>(i)];
        const auto& b = target.points_mm[static_cast<std::size_t>(i)];
        for (int k = 0; k < 3; ++k)
            if (!same(a[k], b[k]))
                return differs("target", "points_mm",
                               "P" + std::to_string(i + 1) + " (" + short_num(a.x()) + ", " + short_num(a.y()) + ", " +
                                   short_num(a.z()) + ")",
                               "(" + short_num(b.x()) + ", " + short_num(b.y()) + ", " + short_num(b.z()) + ")");
    }
    return parsed;
}

Result<Goal> read_goal_file(const std::string& path, const CameraModel& camera, const TargetModel& target) {
    auto text = read_whole_file(path);
    if (!text) return text.error();
    return parse_goal_for(text.value(), path, camera, target);
}

Result<void> write_goal_file(const std::string& path, const Goal& goal) {
    if (!valid_goal_name(goal.name)) return make_error(path + ": goal name \"" + goal.name + "\" is not valid");
    return write_file_atomically(path, goal_to_toml(goal));
}

}  // namespace teleaid
