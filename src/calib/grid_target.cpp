#include "teleaid/calib/grid_target.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "teleaid/calib/camera_file.hpp"
#include "teleaid/sim/rng.hpp"

namespace teleaid {

namespace {

// Ratios closer than this (relative, on the ratio²) are one kind of circle.
constexpr double kSameKindTolerance = 0.02;
// Kinds must differ by this factor in ratio² to be told apart in an image.
constexpr double kMinKindSeparation = 1.5;

// splitmix64: a small deterministic generator for the layout search.
struct SplitMix {
    std::uint64_t x;
    std::uint64_t next() { return splitmix64(x); }
    int below(int n) { return static_cast<int>(next() % static_cast<std::uint64_t>(n)); }
};

void rotate(int rotation, int a, int b, int& x, int& y) {
    switch (rotation & 3) {
        case 0:
            x = a;
            y = b;
            break;
        case 1:
            x = -b;
            y = a;
            break;
        case 2:
            x = -a;
            y = -b;
            break;
        default:
            x = b;
            y = -a;
            break;
    }
}

// Placements of a block given only kinds (no target struct needed by the search).
int count_placements_raw(int rows, int cols, const std::vector<std::uint8_t>& kinds,
                         const std::vector<LatticeCell>& cells, std::vector<Placement>* out, int stop_at) {
    if (out) out->clear();
    if (cells.empty()) return 0;
    int count = 0;
    std::vector<std::pair<int, int>> rotated(cells.size());
    for (int rot = 0; rot < 4; ++rot) {
        int min_c = 1 << 30, max_c = -(1 << 30), min_r = 1 << 30, max_r = -(1 << 30);
        for (std::size_t i = 0; i < cells.size(); ++i) {
            int x, y;
            rotate(rot, cells[i].a, cells[i].b, x, y);
            rotated[i] = {x, y};
            min_c = std::min(min_c, x);
            max_c = std::max(max_c, x);
            min_r = std::min(min_r, y);
            max_r = std::max(max_r, y);
        }
        for (int dr = -min_r; dr + max_r < rows; ++dr)
            for (int dc = -min_c; dc + max_c < cols; ++dc) {
                bool ok = true;
                for (std::size_t i = 0; i < cells.size() && ok; ++i) {
                    if (cells[i].kind < 0) continue;
                    const int id = (rotated[i].second + dr) * cols + rotated[i].first + dc;
                    ok = kinds[static_cast<std::size_t>(id)] == cells[i].kind;
                }
                if (!ok) continue;
                if (out && out->size() < 8) out->push_back(Placement{rot, dc, dr});
                if (++count >= stop_at) return count;
            }
    }
    return count;
}

// Blocks q×q of the grid that decode to one placement only.
int unique_blocks(int rows, int cols, const std::vector<std::uint8_t>& kinds, int q, int stop_after_failures) {
    int unique = 0, failures = 0;
    std::vector<LatticeCell> cells(static_cast<std::size_t>(q * q));
    for (int r0 = 0; r0 + q <= rows; ++r0)
        for (int c0 = 0; c0 + q <= cols; ++c0) {
            for (int i = 0; i < q * q; ++i) {
                const int a = i % q, b = i / q;
                cells[static_cast<std::size_t>(i)] =
                    LatticeCell{a, b, kinds[static_cast<std::size_t>((r0 + b) * cols + c0 + a)]};
            }
            if (count_placements_raw(rows, cols, kinds, cells, nullptr, 2) == 1) {
                ++unique;
            } else if (++failures >= stop_after_failures) {
                return unique;
            }
        }
    return unique;
}

int block_count(int rows, int cols, int q) { return std::max(0, rows - q + 1) * std::max(0, cols - q + 1); }

// Minimal-surprise reading of the TOML: errors name FILE:LINE and the key.
struct TomlReader {
    std::string file;
    std::string error;

    bool failed() const { return !error.empty(); }
    static int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }
    void fail(const toml::node* n, int fallback_line, const std::string& key, const std::string& what) {
        if (failed()) return;
        error = file + ":" + std::to_string(n ? line_of(*n) : fallback_line) + ": key '" + key + "': " + what;
    }
    bool number(const toml::node& n, const std::string& key, double& out) {
        if (const auto* i = n.as_integer())
            out = static_cast<double>(i->get());
        else if (const auto* f = n.as_floating_point())
            out = f->get();
        else
            return fail(&n, 0, key, "expected a number"), false;
        if (!std::isfinite(out)) return fail(&n, 0, key, "must be finite"), false;
        return true;
    }
    bool numbers(const toml::node& n, const std::string& key, std::vector<double>& out) {
        const auto* arr = n.as_array();
        if (!arr) return fail(&n, 0, key, "expected an array of numbers"), false;
        out.clear();
        for (std::size_t i = 0; i < arr->size(); ++i) {
            double v;
            if (!number((*arr)[i], key + " element " + std::to_string(i + 1), v)) return false;
            out.push_back(v);
        }
        return true;
    }
    void only_keys(const toml::table& t, const std::string& section, std::initializer_list<std::string_view> known) {
        for (auto&& [k, node] : t) {
            bool ok = false;
            for (auto s : known) ok = ok || k.str() == s;
            if (!ok) fail(&node, 0, section + "." + std::string(k.str()), "unknown key");
        }
    }
};

}  // namespace

Eigen::Vector3d GridTarget::nominal_point(int row, int col) const {
    return {(col - 0.5 * (cols - 1)) * pitch_mm, (row - 0.5 * (rows - 1)) * pitch_mm, 0.0};
}

void Placement::apply(int a, int b, int& out_col, int& out_row) const {
    rotate(rotation, a, b, out_col, out_row);
    out_col += col;
    out_row += row;
}

int count_placements(const GridTarget& target, const std::vector<LatticeCell>& cells,
                     std::vector<Placement>* placements) {
    return count_placements_raw(target.rows, target.cols, target.kind, cells, placements, 1 << 30);
}

std::vector<int> choose_marker_layout(int rows, int cols) {
    const int n = rows * cols;
    if (n < 4) return {};
    const int qmax = std::min(rows, cols);
    SplitMix rng{0x7e1ea1du + static_cast<std::uint64_t>(rows * 1000 + cols)};
    for (int q = std::min(3, qmax); q <= qmax; ++q) {
        const int blocks = block_count(rows, cols, q);
        // Each block and its three rotations need their own pattern: hopeless when the blocks'
        // patterns would fill more than half of the 2^(q²) possible.
        if (q * q < 20 && 4.0 * blocks > 0.5 * std::ldexp(1.0, q * q)) continue;
        for (double density : {0.3, 0.25, 0.35, 0.2, 0.4}) {
            const int m = std::clamp(static_cast<int>(std::lround(density * n)), 2, n - 1);
            for (int restart = 0; restart < 6; ++restart) {
                std::vector<std::uint8_t> kinds(static_cast<std::size_t>(n), 0);
                std::vector<int> layout;
                while (static_cast<int>(layout.size()) < m) {
                    const int id = rng.below(n);
                    if (kinds[static_cast<std::size_t>(id)]) continue;
                    kinds[static_cast<std::size_t>(id)] = 1;
                    layout.push_back(id);
                }
                int score = unique_blocks(rows, cols, kinds, q, 1 << 30);
                // Hill-climb: move one marker, keep the move unless it makes things worse.
                for (int step = 0; step < 400 && score < blocks; ++step) {
                    const int k = rng.below(m);
                    const int to = rng.below(n);
                    if (kinds[static_cast<std::size_t>(to)]) continue;
                    const int from = layout[static_cast<std::size_t>(k)];
                    kinds[static_cast<std::size_t>(from)] = 0;
                    kinds[static_cast<std::size_t>(to)] = 1;
                    const int s = unique_blocks(rows, cols, kinds, q, blocks - score + 1);
                    if (s >= score) {
                        score = s;
                        layout[static_cast<std::size_t>(k)] = to;
                    } else {
                        kinds[static_cast<std::size_t>(to)] = 0;
                        kinds[static_cast<std::size_t>(from)] = 1;
                    }
                }
                if (score == blocks) {
                    std::sort(layout.begin(), layout.end());
                    return layout;
                }
            }
        }
    }
    return {};
}

Result<GridTarget> make_grid_target(int rows, int cols, double pitch_mm) {
    if (rows < 3 || cols < 3 || rows > 16 || cols > 16) return make_error("the grid must have 3..16 rows and columns");
    if (!(pitch_mm > 0.0) || !std::isfinite(pitch_mm)) return make_error("the pitch must be a positive number of mm");
    GridTarget t;
    t.rows = rows;
    t.cols = cols;
    t.pitch_mm = pitch_mm;
    t.ring_outer_diameter_mm = 0.7 * pitch_mm;
    t.ring_inner_diameter_mm = 0.35 * pitch_mm;
    const double marker_inner = t.ring_outer_diameter_mm / 3.0;
    t.points_mm.resize(static_cast<std::size_t>(t.size()));
    t.outer_diameters_mm.assign(static_cast<std::size_t>(t.size()), t.ring_outer_diameter_mm);
    t.inner_diameters_mm.assign(static_cast<std::size_t>(t.size()), t.ring_inner_diameter_mm);
    for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) t.points_mm[static_cast<std::size_t>(t.id(r, c))] = t.nominal_point(r, c);
    for (int id : choose_marker_layout(rows, cols)) t.inner_diameters_mm[static_cast<std::size_t>(id)] = marker_inner;
    if (auto ok = finish_grid_target(t); !ok) return ok.error();
    return t;
}

Result<void> finish_grid_target(GridTarget& t) {
    const std::size_t n = static_cast<std::size_t>(t.size());
    if (t.rows < 2 || t.cols < 2) return make_error("the grid needs at least 2 rows and 2 columns");
    if (!(t.pitch_mm > 0.0)) return make_error("pitch_mm must be positive");
    if (t.points_mm.size() != n || t.outer_diameters_mm.size() != n || t.inner_diameters_mm.size() != n)
        return make_error("points_mm and the per-circle diameter lists need rows × cols = " + std::to_string(n) +
                          " entries");
    t.kind_ratio_sq.clear();
    t.kind.assign(n, 0);
    std::vector<double> ratio(n);
    for (std::size_t i = 0; i < n; ++i) {
        const double D = t.outer_diameters_mm[i], d = t.inner_diameters_mm[i];
        const std::string which = "circle " + std::to_string(i) + " (row " + std::to_string(i / t.cols) + ", col " +
                                  std::to_string(i % t.cols) + ")";
        if (!(d > 0.0) || !(D > d)) return make_error(which + ": needs 0 < inner diameter < outer diameter");
        if (D > 0.9 * t.pitch_mm)
            return make_error(which + ": outer diameter above 0.9 × pitch: neighbours would merge");
        const Eigen::Vector3d nominal = t.nominal_point(static_cast<int>(i) / t.cols, static_cast<int>(i) % t.cols);
        if ((t.points_mm[i] - nominal).norm() > 0.1 * t.pitch_mm)
            return make_error(which + ": centre is more than 0.1 pitch from the regular grid's");
        ratio[i] = (D / d) * (D / d);
    }
    std::vector<double> sorted = ratio;
    std::sort(sorted.begin(), sorted.end());
    for (double r : sorted)
        if (t.kind_ratio_sq.empty() || r > t.kind_ratio_sq.back() * (1.0 + kSameKindTolerance))
            t.kind_ratio_sq.push_back(r);
    if (t.kind_ratio_sq.size() > 4) return make_error("more than four kinds of circle (distinct ring ratios)");
    for (std::size_t k = 1; k < t.kind_ratio_sq.size(); ++k)
        if (t.kind_ratio_sq[k] < kMinKindSeparation * t.kind_ratio_sq[k - 1])
            return make_error(
                "two ring ratios are too close to tell apart in an image: (outer/inner)² must differ by 1.5×");
    for (std::size_t i = 0; i < n; ++i) {
        std::size_t k = 0;
        while (k + 1 < t.kind_ratio_sq.size() && ratio[i] > t.kind_ratio_sq[k] * (1.0 + kSameKindTolerance)) ++k;
        t.kind[i] = static_cast<std::uint8_t>(k);
    }
    t.decode_block = 0;
    for (int q = 2; q <= std::min(t.rows, t.cols) && t.decode_block == 0; ++q)
        if (unique_blocks(t.rows, t.cols, t.kind, q, 1) == block_count(t.rows, t.cols, q)) t.decode_block = q;
    if (t.decode_block == 0)
        return make_error(
            "no block of the grid identifies its place: the markers (circles of another ring ratio) "
            "are missing or symmetric");
    return {};
}

std::string grid_target_toml(const GridTarget& t) {
    std::ostringstream o;
    o << "# teleaid calibration grid: " << t.cols << " columns x " << t.rows << " rows at " << toml_number(t.pitch_mm)
      << " mm pitch.\n"
      << "# Circle id = row * cols + col; the target frame's origin is the grid's centre, x along a row,\n"
      << "# y down a column (docs/DESIGN.md). Circles whose inner diameter differs are the markers that number\n"
      << "# the grid; every " << t.decode_block << "x" << t.decode_block
      << " block of circles identifies its place. Measure the print: if the pitch is off,\n"
      << "# edit pitch_mm and points_mm (the numbering tolerates 0.1 pitch).\n\n"
      << "[grid]\nrows = " << t.rows << "\ncols = " << t.cols << "\npitch_mm = " << toml_number(t.pitch_mm) << "\n\n"
      << "[target]\nring_outer_diameter_mm = " << toml_number(t.ring_outer_diameter_mm)
      << "\nring_inner_diameter_mm = " << toml_number(t.ring_inner_diameter_mm) << "\npoints_mm = [\n";
    for (int r = 0; r < t.rows; ++r) {
        o << "  ";
        for (int c = 0; c < t.cols; ++c) {
            const Eigen::Vector3d& p = t.points_mm[static_cast<std::size_t>(t.id(r, c))];
            o << "[" << toml_number(p.x()) << ", " << toml_number(p.y()) << ", " << toml_number(p.z()) << "],";
            o << (c + 1 < t.cols ? " " : "\n");
        }
    }
    o << "]\n";
    for (int list = 0; list < 2; ++list) {
        const auto& v = list == 0 ? t.outer_diameters_mm : t.inner_diameters_mm;
        o << (list == 0 ? "ring_outer_diameters_mm" : "ring_inner_diameters_mm") << " = [\n";
        for (int r = 0; r < t.rows; ++r) {
            o << "  ";
            for (int c = 0; c < t.cols; ++c)
                o << toml_number(v[static_cast<std::size_t>(t.id(r, c))]) << (c + 1 < t.cols ? ", " : ",\n");
        }
        o << "]\n";
    }
    return o.str();
}

Result<GridTarget> parse_grid_target(const std::string& text, const std::string& name) {
    toml::table root;
    try {
        root = toml::parse(text, name);
    } catch (const toml::parse_error& e) {
        return make_error(name + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
    }
    TomlReader r{name, {}};
    for (auto&& [k, node] : root)
        if (k.str() != "grid" && k.str() != "target") r.fail(&node, 0, std::string(k.str()), "unknown section");
    const toml::table* grid = root["grid"].as_table();
    const toml::table* target = root["target"].as_table();
    if (!r.failed() && !grid) return make_error(name + ": no [grid] table (rows, cols, pitch_mm)");
    if (!r.failed() && !target) return make_error(name + ": no [target] table");
    if (r.failed()) return make_error(r.error);
    r.only_keys(*grid, "grid", {"rows", "cols", "pitch_mm"});
    r.only_keys(*target, "target",
                {"ring_outer_diameter_mm", "ring_inner_diameter_mm", "points_mm", "ring_outer_diameters_mm",
                 "ring_inner_diameters_mm"});
    GridTarget t;
    const auto integer = [&](const char* key, int& out) {
        const toml::node* n = grid->get(key);
        if (!n) return r.fail(nullptr, grid->source().begin.line, std::string("grid.") + key, "missing");
        const auto* i = n->as_integer();
        if (!i || i->get() < 2 || i->get() > 64)
            return r.fail(n, 0, std::string("grid.") + key, "expected an integer in 2..64");
        out = static_cast<int>(i->get());
    };
    integer("rows", t.rows);
    integer("cols", t.cols);
    if (const toml::node* n = grid->get("pitch_mm"); n && !r.failed()) {
        if (r.number(*n, "grid.pitch_mm", t.pitch_mm) && !(t.pitch_mm > 0.0))
            r.fail(n, 0, "grid.pitch_mm", "must be positive");
    } else if (!r.failed()) {
        r.fail(nullptr, grid->source().begin.line, "grid.pitch_mm", "missing");
    }
    for (const char* key : {"ring_outer_diameter_mm", "ring_inner_diameter_mm"}) {
        const toml::node* n = target->get(key);
        if (r.failed()) break;
        if (!n) {
            r.fail(nullptr, target->source().begin.line, std::string("target.") + key, "missing");
            break;
        }
        r.number(*n, std::string("target.") + key, key[5] == 'o' ? t.ring_outer_diameter_mm : t.ring_inner_diameter_mm);
    }
    if (r.failed()) return make_error(r.error);
    const std::size_t count = static_cast<std::size_t>(t.size());
    const toml::node* pts = target->get("points_mm");
    if (!pts) {
        for (int row = 0; row < t.rows; ++row)
            for (int col = 0; col < t.cols; ++col) t.points_mm.push_back(t.nominal_point(row, col));
    } else if (const auto* arr = pts->as_array(); !arr || arr->size() != count) {
        r.fail(pts, 0, "target.points_mm", "expected rows × cols = " + std::to_string(count) + " points [x, y, z]");
    } else {
        for (std::size_t i = 0; i < count && !r.failed(); ++i) {
            std::vector<double> xyz;
            const std::string key = "target.points_mm point " + std::to_string(i + 1);
            if (!r.numbers((*arr)[i], key, xyz)) break;
            if (xyz.size() != 3)
                r.fail(&(*arr)[i], 0, key, "expected [x, y, z]");
            else
                t.points_mm.emplace_back(xyz[0], xyz[1], xyz[2]);
        }
    }
    for (int list = 0; list < 2 && !r.failed(); ++list) {
        const char* key = list == 0 ? "ring_outer_diameters_mm" : "ring_inner_diameters_mm";
        auto& out = list == 0 ? t.outer_diameters_mm : t.inner_diameters_mm;
        const toml::node* n = target->get(key);
        if (!n) {
            out.assign(count, list == 0 ? t.ring_outer_diameter_mm : t.ring_inner_diameter_mm);
            continue;
        }
        if (r.numbers(*n, std::string("target.") + key, out) && out.size() != count)
            r.fail(n, 0, std::string("target.") + key, "expected rows × cols = " + std::to_string(count) + " numbers");
    }
    if (r.failed()) return make_error(r.error);
    if (auto ok = finish_grid_target(t); !ok) return make_error(name + ": " + ok.message());
    return t;
}

Result<GridTarget> load_grid_target(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return make_error(path + ": cannot open");
    std::ostringstream s;
    s << f.rdbuf();
    return parse_grid_target(s.str(), path);
}

}  // namespace teleaid
