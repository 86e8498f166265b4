#include "teleaid/calib/camera_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "teleaid/image/input_file.hpp"

namespace teleaid {

namespace {

std::string trim(const std::string& s) {
    const std::size_t a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) return "";
    const std::size_t b = s.find_last_not_of(" \t\r");
    return s.substr(a, b - a + 1);
}

// One "key: value" line of the YAML subset, with its indentation.
struct YamlLine {
    int number = 0;
    int indent = 0;
    std::string key;
    std::string value;  // may continue on the next lines when it opens a '['
};

struct Matrix {
    int rows = 0, cols = 0, line = 0;
    std::vector<double> data;
    bool present = false;
};

}  // namespace

std::string toml_number(double v) {
    // The shortest text that reads back as the same double.
    char buf[40];
    for (int digits = 12; digits <= 17; ++digits) {
        std::snprintf(buf, sizeof buf, "%.*g", digits, v);
        if (std::strtod(buf, nullptr) == v) break;
    }
    std::string s = buf;
    // TOML wants a float to look like one.
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

std::string camera_toml(const CameraModel& c, const std::string& comment) {
    std::ostringstream o;
    std::istringstream lines(comment);
    for (std::string l; std::getline(lines, l);) o << (l.empty() ? "#" : "# " + l) << "\n";
    if (!comment.empty()) o << "\n";
    o << "[camera]\n"
      << "width = " << c.width << "\n"
      << "height = " << c.height << "\n"
      << "fx = " << toml_number(c.fx) << "\n"
      << "fy = " << toml_number(c.fy) << "\n"
      << "cx = " << toml_number(c.cx) << "\n"
      << "cy = " << toml_number(c.cy) << "\n"
      << "distortion = [" << toml_number(c.distortion[0]) << ", " << toml_number(c.distortion[1]) << ", "
      << toml_number(c.distortion[2]) << ", " << toml_number(c.distortion[3]) << ", " << toml_number(c.distortion[4])
      << "]  # k1, k2, p1, p2, k3 (plumb_bob)\n";
    return o.str();
}

std::string camera_yaml(const CameraModel& c, const std::string& name) {
    std::ostringstream o;
    o << "image_width: " << c.width << "\n"
      << "image_height: " << c.height << "\n"
      << "camera_name: " << name << "\n"
      << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << toml_number(c.fx) << ", 0, " << toml_number(c.cx)
      << ", 0, " << toml_number(c.fy) << ", " << toml_number(c.cy) << ", 0, 0, 1]\n"
      << "distortion_model: plumb_bob\n"
      << "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [" << toml_number(c.distortion[0]) << ", "
      << toml_number(c.distortion[1]) << ", " << toml_number(c.distortion[2]) << ", " << toml_number(c.distortion[3])
      << ", " << toml_number(c.distortion[4]) << "]\n"
      << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
      << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << toml_number(c.fx) << ", 0, " << toml_number(c.cx)
      << ", 0, 0, " << toml_number(c.fy) << ", " << toml_number(c.cy) << ", 0, 0, 0, 1, 0]\n";
    return o.str();
}

namespace {

Error at_line(const std::string& name, int line, const std::string& what) {
    return make_error(name + ":" + std::to_string(line) + ": " + what);
}

// The text as key/value lines, comments and the YAML header dropped; a value that opens '['
// runs until the matching ']'.
Result<std::vector<YamlLine>> yaml_lines(const std::string& text, const std::string& name) {
    std::vector<YamlLine> lines;
    std::istringstream in(text);
    std::string raw;
    int number = 0;
    while (std::getline(in, raw)) {
        ++number;
        std::string s = raw;
        if (const std::size_t hash = s.find('#'); hash != std::string::npos) s.resize(hash);
        if (trim(s).empty() || trim(s).rfind("%YAML", 0) == 0 || trim(s) == "---") continue;
        YamlLine l;
        l.number = number;
        l.indent = static_cast<int>(s.find_first_not_of(' '));
        const std::size_t colon = s.find(':');
        if (colon == std::string::npos) return at_line(name, number, "expected 'key: value'");
        l.key = trim(s.substr(0, colon));
        l.value = trim(s.substr(colon + 1));
        if (l.value.rfind("!!opencv-matrix", 0) == 0) l.value = trim(l.value.substr(15));
        if (!l.value.empty() && l.value[0] == '[') {
            while (l.value.find(']') == std::string::npos && std::getline(in, raw)) {
                ++number;
                std::string more = raw;
                if (const std::size_t hash = more.find('#'); hash != std::string::npos) more.resize(hash);
                l.value += " " + trim(more);
            }
            if (l.value.find(']') == std::string::npos) return at_line(name, l.number, "'[' without ']'");
        }
        lines.push_back(l);
    }
    return lines;
}

bool positive_int(const YamlLine& l, int& out) {
    char* end = nullptr;
    const long v = std::strtol(l.value.c_str(), &end, 10);
    if (l.value.empty() || *end != '\0' || v < 1 || v > 100000) return false;
    out = static_cast<int>(v);
    return true;
}

// The matrix whose key is lines[i]: its indented rows, cols and data below it.
Result<void> read_matrix(const std::vector<YamlLine>& lines, std::size_t i, const std::string& name, Matrix& m) {
    const YamlLine& l = lines[i];
    m.present = true;
    m.line = l.number;
    for (std::size_t j = i + 1; j < lines.size() && lines[j].indent > 0; ++j) {
        const YamlLine& c = lines[j];
        if (c.key == "rows" || c.key == "cols") {
            if (!positive_int(c, c.key == "rows" ? m.rows : m.cols))
                return at_line(name, c.number, c.key + ": expected a positive integer");
        } else if (c.key == "data") {
            const std::size_t a = c.value.find('['), b = c.value.rfind(']');
            if (a == std::string::npos || b == std::string::npos || b < a)
                return at_line(name, c.number, "data: expected [numbers]");
            std::string list = c.value.substr(a + 1, b - a - 1);
            std::istringstream items(list);
            for (std::string item; std::getline(items, item, ',');) {
                item = trim(item);
                if (item.empty()) continue;
                char* end = nullptr;
                const double v = std::strtod(item.c_str(), &end);
                if (*end != '\0' || !std::isfinite(v))
                    return at_line(name, c.number, "data: not a number: '" + item + "'");
                m.data.push_back(v);
            }
        } else if (c.key != "dt") {
            return at_line(name, c.number, l.key + ": unexpected key '" + c.key + "'");
        }
    }
    return {};
}

// The camera from its matrices: a pinhole without skew, plumb_bob distortion (4 or 5 terms).
Result<CameraModel> camera_from_matrices(const Matrix& K, const Matrix& D, const std::string& name, int width,
                                         int height) {
    CameraModel cam;
    cam.width = width;
    cam.height = height;
    cam.fx = K.data[0];
    cam.fy = K.data[4];
    cam.cx = K.data[2];
    cam.cy = K.data[5];
    // The focal lengths first: the skew test is relative to fx.
    if (!(cam.fx > 0.0) || !(cam.fy > 0.0) || !std::isfinite(cam.fx) || !std::isfinite(cam.fy))
        return at_line(name, K.line,
                       "camera_matrix: focal lengths must be positive (fx = " + std::to_string(cam.fx) +
                           ", fy = " + std::to_string(cam.fy) + ")");
    if (std::abs(K.data[1]) > 1e-9 * cam.fx) return at_line(name, K.line, "camera_matrix: skew is not supported");
    if (K.data[3] != 0.0 || K.data[6] != 0.0 || K.data[7] != 0.0 || K.data[8] != 1.0)
        return at_line(name, K.line, "camera_matrix: expected [fx, 0, cx, 0, fy, cy, 0, 0, 1]");
    cam.distortion = {};
    if (D.present) {
        if (D.data.size() < 4)
            return at_line(
                name, D.line,
                "distortion_coefficients: expected 4 or 5 (plumb_bob), got " + std::to_string(D.data.size()));
        for (std::size_t k = 5; k < D.data.size(); ++k)
            if (D.data[k] != 0.0)
                return at_line(name, D.line, "distortion_coefficients: more than 5 non-zero: not the plumb_bob model");
        for (std::size_t k = 0; k < std::min<std::size_t>(5, D.data.size()); ++k) cam.distortion[k] = D.data[k];
    }
    return cam;
}

}  // namespace

Result<CameraModel> parse_camera_yaml(const std::string& text, const std::string& name, int fallback_width,
                                      int fallback_height) {
    Result<std::vector<YamlLine>> parsed = yaml_lines(text, name);
    if (!parsed) return parsed.error();
    const std::vector<YamlLine>& lines = *parsed;
    int width = 0, height = 0;
    std::string model;
    Matrix K, D;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const YamlLine& l = lines[i];
        if (l.indent > 0) continue;
        if (l.key == "image_width" || l.key == "image_height") {
            if (!positive_int(l, l.key == "image_width" ? width : height))
                return at_line(name, l.number, l.key + ": expected a positive integer");
        } else if (l.key == "distortion_model") {
            model = l.value;
            if (model.size() >= 2 && (model.front() == '"' || model.front() == '\''))
                model = model.substr(1, model.size() - 2);
        } else if (l.key == "camera_matrix" || l.key == "distortion_coefficients") {
            if (Result<void> r = read_matrix(lines, i, name, l.key == "camera_matrix" ? K : D); !r) return r.error();
        }
    }
    if (!K.present) return make_error(name + ": no camera_matrix");
    if (K.data.size() != 9 || (K.rows && K.rows != 3) || (K.cols && K.cols != 3))
        return at_line(name, K.line, "camera_matrix: expected 3 x 3 = 9 numbers, got " + std::to_string(K.data.size()));
    if (!model.empty() && model != "plumb_bob" && model != "radtan")
        return make_error(name + ": distortion_model '" + model +
                          "' is not plumb_bob (the only lens model teleaid has)");
    width = width ? width : fallback_width;
    height = height ? height : fallback_height;
    if (width <= 0 || height <= 0) return make_error(name + ": no image_width / image_height");
    return camera_from_matrices(K, D, name, width, height);
}

Result<CameraModel> load_camera_yaml(const std::string& path, int fallback_width, int fallback_height) {
    auto text = read_input_file(path, 1u << 20, "camera file");
    if (!text) return text.error();
    return parse_camera_yaml(*text, path, fallback_width, fallback_height);
}

}  // namespace teleaid
