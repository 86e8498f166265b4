// teleaid calibrate: camera calibration from views of the circle grid (paper §4.4), the grid's
// printable target, synthetic views for testing, and camera-info YAML import/export.
#include <sys/stat.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "commands.hpp"
#include "json.hpp"
#include "options.hpp"
#include "teleaid/calib/calibrate_images.hpp"
#include "teleaid/calib/camera_file.hpp"
#include "teleaid/calib/grid_renderer.hpp"
#include "teleaid/calib/grid_target.hpp"
#include "teleaid/calib/target_print.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/atomic_file.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/image/y4m.hpp"

namespace teleaid::app {

namespace {

const char* kHelp =
    "usage:\n"
    "  teleaid calibrate --target DIR/target.toml --out camera.toml [options] IMAGE.pgm... | SEQUENCE.y4m...\n"
    "      detect the grid in every view, calibrate, write the [camera] section (atomically)\n"
    "      --tangential        also estimate p1, p2      --k3      also estimate k3\n"
    "      --rounds N          detection rounds (2: re-measure centres through the first estimate)\n"
    "      --frame-step N      Y4M: use every Nth frame  --max-views M  Y4M: at most M frames, evenly spread (60)\n"
    "      --export-yaml F     also write the result as a ROS/OpenCV camera-info YAML\n"
    "      --report F.json     per-view and overall results as JSON\n"
    "  teleaid calibrate --make-target --out-dir DIR [--rows R] [--cols C] [--pitch-mm P] [--dpi D] [--margin-mm M]\n"
    "      write DIR/target.toml, DIR/target.png (at D dpi, 300) and DIR/target.pdf (vector); 7 x 9 at 20 mm\n"
    "  teleaid calibrate --simulate N --out-dir DIR [--config FILE] [--seed S] [--noise SIGMA] [--blur PX]\n"
    "                    [--decoys-every K] [--empty-views E] [--supersample S] [--rows R --cols C --pitch-mm P]\n"
    "      render N synthetic views (and E without the grid) of a known camera: DIR/view_NN.pgm,\n"
    "      DIR/target.toml, DIR/truth_camera.toml (default camera: fx 580, fy 578, cx 322.3, cy 236.8,\n"
    "      k1 -0.25, k2 0.08; --config takes [camera] from a teleaid config instead)\n"
    "  teleaid calibrate --import-yaml F --out camera.toml [--width W --height H]\n"
    "  teleaid calibrate --export-yaml F --config camera.toml\n"
    "Live V4L2 capture of views is not built: record a Y4M and calibrate from it.\n";

int fail(const std::string& what) {
    std::fprintf(stderr, "teleaid calibrate: %s\n", what.c_str());
    return 1;
}

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Result<void> make_dir(const std::string& dir) {
    if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
        return make_error(dir + ": cannot create: " + std::strerror(errno));
    return {};
}

// --rows/--cols/--pitch-mm, or the defaults.
Result<GridTarget> target_from_options(Options& opt) {
    auto rows = opt.number("--rows", 7), cols = opt.number("--cols", 9), pitch = opt.number("--pitch-mm", 20.0);
    for (auto* r : {&rows, &cols, &pitch})
        if (!*r) return r->error();
    return make_grid_target(static_cast<int>(*rows), static_cast<int>(*cols), *pitch);
}

int make_target(Options& opt) {
    const std::string dir = opt.out_dir("calibrate --make-target");
    auto dpi = opt.number("--dpi", 300.0), margin = opt.number("--margin-mm", -1.0);
    if (!dpi || !margin) return fail(!dpi ? dpi.message() : margin.message());
    auto target = target_from_options(opt);
    if (!target) return fail(target.message());
    if (!opt.rest().empty()) return fail("unexpected argument '" + opt.rest()[0] + "'");
    if (dir.empty()) return fail("--make-target needs --out-dir DIR");
    if (auto r = make_dir(dir); !r) return fail(r.message());
    PrintLayout layout;
    layout.dpi = *dpi;
    layout.margin_mm = *margin;
    if (auto r = write_file_atomically(dir + "/target.toml", grid_target_toml(*target)); !r) return fail(r.message());
    if (auto r = write_target_png(*target, dir + "/target.png", layout); !r) return fail(r.message());
    if (auto r = write_target_pdf(*target, dir + "/target.pdf", layout); !r) return fail(r.message());
    double w, h, bar;
    print_page_size(*target, layout, w, h, bar);
    std::printf(
        "%s/target.toml, target.png (%.0f dpi), target.pdf: %d x %d circles at %g mm, page %.1f x %.1f mm.\n"
        "Print at 100%% (no fit-to-page) on stiff card, check that the bar is %g mm, mount it flat.\n",
        dir.c_str(), layout.dpi, target->cols, target->rows, target->pitch_mm, w, h, bar);
    return 0;
}

int simulate(Options& opt, int count) {
    const std::string dir = opt.out_dir("calibrate --simulate"), config_path = opt.value("--config");
    auto seed = opt.number("--seed", 1), noise = opt.number("--noise", 2.0), blur = opt.number("--blur", 0.8);
    auto decoys_every = opt.number("--decoys-every", 4), empty = opt.number("--empty-views", 1);
    auto supersample = opt.number("--supersample", 8);
    for (auto* r : {&seed, &noise, &blur, &decoys_every, &empty, &supersample})
        if (!*r) return fail(r->message());
    auto target = target_from_options(opt);
    if (!target) return fail(target.message());
    if (!opt.rest().empty()) return fail("unexpected argument '" + opt.rest()[0] + "'");
    if (dir.empty() || count < 1 || count > 1000) return fail("--simulate N (1..1000) needs --out-dir DIR");
    CameraModel camera = simulated_calibration_camera();
    if (!config_path.empty()) {
        auto config = load_config(config_path);
        if (!config) return fail(config.message());
        camera = config->camera;
    }
    if (auto r = make_dir(dir); !r) return fail(r.message());
    if (auto r = write_file_atomically(dir + "/target.toml", grid_target_toml(*target)); !r) return fail(r.message());
    const std::string truth_toml = camera_toml(camera, "the camera the synthetic views were rendered with");
    if (auto r = write_file_atomically(dir + "/truth_camera.toml", truth_toml); !r) return fail(r.message());
    GridRenderer renderer(camera, *target);
    Image image(camera.width, camera.height);
    const auto poses = sample_calibration_poses(camera, *target, count, static_cast<std::uint64_t>(*seed));
    const int total = count + static_cast<int>(*empty);
    for (int k = 0; k < total; ++k) {
        GridScene scene;
        scene.T_camera_target = poses[static_cast<std::size_t>(k % count)];
        scene.noise_sigma = *noise;
        scene.blur_sigma_px = *blur;
        scene.supersample = static_cast<int>(*supersample);
        scene.seed = static_cast<std::uint64_t>(*seed) * 1000 + static_cast<std::uint64_t>(k);
        const bool grid = k < count;
        scene.grid_present = grid;
        scene.decoys =
            !grid                                                                                               ? 6
            : (*decoys_every > 0 && k % static_cast<int>(*decoys_every) == static_cast<int>(*decoys_every) - 1) ? 4
                                                                                                                : 0;
        const GridTruth truth = renderer.render(scene, image.mutable_view());
        char name[32];
        std::snprintf(name, sizeof name, "/view_%02d.pgm", k);
        if (auto r = write_pgm(dir + name, image.view()); !r) return fail(r.message());
        std::printf("%s%s: %d circles fully in view, %d decoys%s\n", dir.c_str(), name, truth.visible_count,
                    static_cast<int>(truth.decoys_px.size()), grid ? "" : " (no grid)");
    }
    return 0;
}

// Frames of the inputs: PGM files, and Y4M sequences subsampled.
Result<std::vector<ViewImage>> read_views(const std::vector<std::string>& paths, int every, int max_views) {
    std::vector<ViewImage> out;
    for (const std::string& p : paths) {
        if (ends_with(p, ".y4m")) {
            auto reader = Y4mReader::open(p);
            if (!reader) return reader.error();
            const Y4mHeader& h = (*reader)->header();
            std::vector<ViewImage> frames;
            Image frame(h.width, h.height);
            for (int index = 0;; ++index) {
                auto got = (*reader)->read_frame(frame.mutable_view());
                if (!got) return got.error();
                if (!*got) break;
                if (index % every == 0) frames.push_back(ViewImage{p + "#" + std::to_string(index), frame});
            }
            // Evenly spread when there are more frames than wanted.
            const std::size_t n = frames.size(), m = static_cast<std::size_t>(max_views);
            for (std::size_t k = 0; k < std::min(n, m); ++k) out.push_back(std::move(frames[n <= m ? k : k * n / m]));
        } else {
            auto image = read_pgm(p);
            if (!image) return image.error();
            out.push_back(ViewImage{p, std::move(*image)});
        }
    }
    return out;
}

std::string report_json(const ImageCalibration& c) {
    const CalibrationResult& r = c.result;
    json::Object o;
    json::Object cam;
    cam.add("width", std::to_string(r.camera.width)).add("height", std::to_string(r.camera.height));
    cam.add("fx", json::number(r.camera.fx)).add("fy", json::number(r.camera.fy));
    cam.add("cx", json::number(r.camera.cx)).add("cy", json::number(r.camera.cy));
    std::string d = "[";
    for (int k = 0; k < 5; ++k) d += (k ? ", " : "") + json::number(r.camera.distortion[static_cast<std::size_t>(k)]);
    cam.add("distortion", d + "]");
    o.add("camera", cam.str());
    json::Object sd;
    for (int k = 0; k < kCalibParams; ++k)
        sd.add(kCalibParamNames[k], json::number(r.stddev[static_cast<std::size_t>(k)]));
    o.add("stddev", sd.str());
    o.add("rms_px", json::number(r.rms_px))
        .add("points", std::to_string(r.points))
        .add("outliers", std::to_string(r.outliers));
    o.add_string("initialisation", r.initialisation);
    std::string views = "[";
    for (std::size_t i = 0; i < c.reports.size(); ++i) {
        const ViewReport& v = c.reports[i];
        json::Object vo;
        vo.add_string("image", v.name).add_bool("found", v.found);
        if (!v.found) vo.add_string("reason", v.reason);
        vo.add("points", std::to_string(v.points_used));
        for (const auto& res : r.views)
            if (res.name == v.name) {
                vo.add("rms_px", json::number(res.rms_px)).add("tilt_deg", json::number(res.tilt_deg, 4));
                vo.add("T_camera_target", json::matrix4(res.T_camera_target));
            }
        views += (i ? ", " : "") + vo.str();
    }
    o.add("views", views + "]");
    std::string warnings = "[";
    for (std::size_t i = 0; i < r.warnings.size(); ++i) warnings += (i ? ", " : "") + json::quote(r.warnings[i]);
    o.add("warnings", warnings + "]");
    return o.str();
}

int calibrate(Options& opt) {
    const std::string target_path = opt.value("--target"), out = opt.value("--out"), yaml = opt.value("--export-yaml");
    const std::string report = opt.value("--report");
    CalibrationOptions options;
    options.tangential = opt.flag("--tangential");
    options.k3 = opt.flag("--k3");
    // --every is the PNG cadence elsewhere; here the frame decimation is --frame-step.
    auto every = Options::whole_number("--frame-step", opt.renamed("calibrate", "--every", "--frame-step", "1"));
    auto rounds = opt.integer("--rounds", 2), max_views = opt.integer("--max-views", 60);
    for (auto* r : {&rounds, &every, &max_views})
        if (!*r) return fail(r->message());
    const auto inputs = opt.rest();
    for (const auto& a : inputs)
        if (a.rfind("--", 0) == 0) return fail("unknown option '" + a + "'\n" + kHelp);
    if (target_path.empty() || out.empty() || inputs.empty()) {
        std::fputs(kHelp, stderr);
        return 2;
    }
    if (*rounds < 1 || *every < 1 || *max_views < 3)
        return fail("--rounds, --frame-step must be >= 1 and --max-views >= 3");
    auto target = load_grid_target(target_path);
    if (!target) return fail(target.message());
    auto views = read_views(inputs, static_cast<int>(*every), static_cast<int>(*max_views));
    if (!views) return fail(views.message());
    auto result = calibrate_images(*views, *target, options, {}, static_cast<int>(*rounds));
    if (!result) return fail(result.message());
    const CalibrationResult& r = result->result;
    int found = 0;
    for (const ViewReport& v : result->reports) {
        if (v.found) {
            ++found;
            double rms = 0.0, tilt = 0.0;
            for (const auto& vr : r.views)
                if (vr.name == v.name) {
                    rms = vr.rms_px;
                    tilt = vr.tilt_deg;
                }
            std::printf("  %-32s %3d circles  RMS %.3f px  tilt %4.1f°\n", v.name.c_str(), v.points_used, rms, tilt);
        } else {
            std::printf("  %-32s skipped: %s\n", v.name.c_str(), v.reason.c_str());
        }
    }
    std::printf("%d of %zu views used, %d points (%d outliers dropped), %d rounds, start: %s\n", found,
                result->reports.size(), r.points, r.outliers, result->rounds, r.initialisation.c_str());
    std::printf("RMS reprojection %.4f px\n", r.rms_px);
    const double values[kCalibParams] = {r.camera.fx,
                                         r.camera.fy,
                                         r.camera.cx,
                                         r.camera.cy,
                                         r.camera.distortion[0],
                                         r.camera.distortion[1],
                                         r.camera.distortion[2],
                                         r.camera.distortion[3],
                                         r.camera.distortion[4]};
    for (int k = 0; k < kCalibParams; ++k) {
        if (r.free[static_cast<std::size_t>(k)])
            std::printf("  %-3s %12.6f ± %.6f\n", kCalibParamNames[k], values[k],
                        r.stddev[static_cast<std::size_t>(k)]);
        else
            std::printf("  %-3s %12.6f (held)\n", kCalibParamNames[k], values[k]);
    }
    for (const auto& w : r.warnings) std::printf("warning: %s\n", w.c_str());
    char comment[512];
    std::snprintf(comment, sizeof comment,
                  "teleaid calibrate: %d views, %d points, RMS %.4f px\n"
                  "σ: fx %.3g, fy %.3g, cx %.3g, cy %.3g, k1 %.3g, k2 %.3g (px; k dimensionless)",
                  found, r.points, r.rms_px, r.stddev[kFx], r.stddev[kFy], r.stddev[kCx], r.stddev[kCy], r.stddev[kK1],
                  r.stddev[kK2]);
    if (auto w = write_file_atomically(out, camera_toml(r.camera, comment)); !w) return fail(w.message());
    std::printf("wrote %s\n", out.c_str());
    if (!yaml.empty()) {
        if (auto w = write_file_atomically(yaml, camera_yaml(r.camera)); !w) return fail(w.message());
        std::printf("wrote %s\n", yaml.c_str());
    }
    if (!report.empty()) {
        if (auto w = write_file_atomically(report, report_json(*result) + "\n"); !w) return fail(w.message());
        std::printf("wrote %s\n", report.c_str());
    }
    return 0;
}

}  // namespace

int cmd_calibrate(int argc, char** argv) {
    Options opt(argc, argv);
    if (argc == 0 || opt.flag("--help") || opt.flag("-h")) {
        std::fputs(kHelp, argc == 0 ? stderr : stdout);
        return argc == 0 ? 2 : 0;
    }
    if (opt.flag("--make-target")) return make_target(opt);
    const std::string simulate_count = opt.value("--simulate");
    if (!simulate_count.empty()) return simulate(opt, std::atoi(simulate_count.c_str()));
    const std::string import_yaml = opt.value("--import-yaml");
    if (!import_yaml.empty()) {
        const std::string out = opt.value("--out");
        auto w = opt.number("--width", 0), h = opt.number("--height", 0);
        if (!w || !h) return fail(!w ? w.message() : h.message());
        if (out.empty()) return fail("--import-yaml needs --out camera.toml");
        auto camera = load_camera_yaml(import_yaml, static_cast<int>(*w), static_cast<int>(*h));
        if (!camera) return fail(camera.message());
        // Through teleaid's own config reader: what is written must load.
        const std::string text = camera_toml(*camera, "imported from " + import_yaml);
        if (auto check = parse_config(text, out); !check) return fail(check.message());
        if (auto wr = write_file_atomically(out, text); !wr) return fail(wr.message());
        std::printf("wrote %s\n", out.c_str());
        return 0;
    }
    const std::string export_yaml = opt.value("--export-yaml");
    const std::string config_path = opt.value("--config");
    if (!export_yaml.empty() && !config_path.empty()) {
        auto config = load_config(config_path);
        if (!config) return fail(config.message());
        if (auto wr = write_file_atomically(export_yaml, camera_yaml(config->camera)); !wr) return fail(wr.message());
        std::printf("wrote %s\n", export_yaml.c_str());
        return 0;
    }
    return calibrate(opt);
}

}  // namespace teleaid::app
