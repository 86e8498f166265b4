// teleaid render: one synthetic frame and its ground truth (the synthetic camera, sim/).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>

#include "commands.hpp"
#include "json.hpp"
#include "options.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid::app {

namespace {

const char* kRenderHelp =
    "usage: teleaid render --config FILE --pose X,Y,Z,PITCH,YAW,ROLL --out F.pgm [options]\n"
    "Renders the target at T_camera_target (translation in mm; rotation in degrees, R = Rz(roll)\n"
    "Ry(yaw) Rx(pitch); all zero but Z is the target head-on and upright) and writes F.pgm and its\n"
    "truth F.json (T_camera_target, points_px, visible, ring_minor_px, target_present).\n"
    "options: --noise SIGMA  --blur SIGMA_PX  --contrast C (0..1)  --white LEVEL  --black LEVEL\n"
    "         --shading S  --clutter N  --decoys N  --extra-cccs N  --hide I,J (ring numbers 1..5)\n"
    "         --motion DU,DV (px)  --seed N\n";

}  // namespace

std::string truth_json(const std::string& image, const RenderTruth& t, const SceneParams& s) {
    json::Object o;
    o.add_string("image", image);
    o.add("T_camera_target", json::matrix4(t.T_camera_target));
    o.add("points_px", json::points(t.points_px, 10));
    std::string vis = "[", minor = "[";
    for (int i = 0; i < kTargetPoints; ++i) {
        vis += std::string(i ? ", " : "") + (t.visible[i] ? "true" : "false");
        minor += (i ? ", " : "") + json::number(t.ring_minor_px[i], 6);
    }
    o.add("visible", vis + "]");
    o.add("ring_minor_px", minor + "]");
    o.add_bool("target_present", t.target_present);
    o.add_bool("expect_found", t.target_present);
    json::Object r;
    r.add("noise_sigma", json::number(s.noise_sigma, 6))
        .add("blur_sigma", json::number(s.blur_sigma_px, 6))
        .add("contrast", json::number(s.contrast, 6))
        .add("white", json::number(s.white_level, 6))
        .add("black", json::number(s.black_level, 6))
        .add("shading", json::number(s.shading, 6))
        .add("clutter", std::to_string(s.clutter))
        .add("decoys", std::to_string(s.decoys))
        .add("extra_cccs", std::to_string(s.extra_cccs))
        .add("seed", std::to_string(s.seed));
    o.add("render", r.str());
    return o.str();
}

int cmd_render(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.printed_help(kRenderHelp)) return 0;
    const std::string config_path = opt.value("--config"), out = opt.value("--out");
    auto pose = opt.numbers("--pose");
    SceneParams scene;
    auto noise = opt.number("--noise", 0.0), blur = opt.number("--blur", 0.0),
         contrast = opt.number("--contrast", scene.contrast);
    auto white = opt.number("--white", scene.white_level), black = opt.number("--black", scene.black_level);
    auto shading = opt.number("--shading", 0.0), clutter = opt.number("--clutter", 0),
         decoys = opt.number("--decoys", 0);
    auto extra = opt.number("--extra-cccs", 0), seed = opt.number("--seed", 1);
    auto hide = opt.numbers("--hide");
    auto motion = opt.numbers("--motion");
    for (const auto* r : {&noise, &blur, &contrast, &white, &black, &shading, &clutter, &decoys, &extra, &seed}) {
        if (!*r) {
            std::fprintf(stderr, "teleaid render: %s\n", r->message().c_str());
            return 2;
        }
    }
    for (const auto* r : {&pose, &hide, &motion}) {
        if (!*r) {
            std::fprintf(stderr, "teleaid render: %s\n", r->message().c_str());
            return 2;
        }
    }
    const auto rest = opt.rest();
    if (!rest.empty()) {
        std::fprintf(stderr, "teleaid render: unexpected argument '%s'\n%s", rest[0].c_str(), kRenderHelp);
        return 2;
    }
    if (config_path.empty() || out.empty() || pose->size() != 6) {
        std::fputs(kRenderHelp, stderr);
        return 2;
    }
    auto config = load_config(config_path);
    if (!config) {
        std::fprintf(stderr, "teleaid render: %s\n", config.message().c_str());
        return 1;
    }
    constexpr double kDeg = std::numbers::pi / 180.0;
    const auto& p = *pose;
    scene.T_camera_target = make_transform(rotation_from_pitch_yaw_roll({p[3] * kDeg, p[4] * kDeg, p[5] * kDeg}),
                                           Eigen::Vector3d(p[0], p[1], p[2]));
    scene.noise_sigma = *noise;
    scene.blur_sigma_px = *blur;
    scene.contrast = *contrast;
    scene.white_level = *white;
    scene.black_level = *black;
    scene.shading = *shading;
    scene.clutter = static_cast<int>(*clutter);
    scene.decoys = static_cast<int>(*decoys);
    scene.extra_cccs = static_cast<int>(*extra);
    scene.seed = static_cast<std::uint64_t>(*seed);
    for (double h : *hide) {
        const int i = static_cast<int>(h);
        if (i < 1 || i > kTargetPoints) {
            std::fprintf(stderr, "teleaid render: --hide takes ring numbers 1..5\n");
            return 2;
        }
        scene.ring_present[i - 1] = false;
    }
    if (motion->size() == 2) {
        scene.motion_blur_px[0] = (*motion)[0];
        scene.motion_blur_px[1] = (*motion)[1];
    }
    SyntheticRenderer renderer(config->camera, config->target);
    Image image(config->camera.width, config->camera.height);
    const RenderTruth truth = renderer.render(scene, image.mutable_view());
    if (auto w = write_pgm(out, image.view()); !w) {
        std::fprintf(stderr, "teleaid render: %s\n", w.message().c_str());
        return 1;
    }
    std::string truth_path = out;
    if (truth_path.size() > 4 && truth_path.substr(truth_path.size() - 4) == ".pgm")
        truth_path.resize(truth_path.size() - 4);
    truth_path += ".json";
    std::ofstream f(truth_path);
    f << truth_json(out, truth, scene) << "\n";
    if (!f) {
        std::fprintf(stderr, "teleaid render: %s: cannot write\n", truth_path.c_str());
        return 1;
    }
    std::printf("%s\n", truth_json(out, truth, scene).c_str());
    return 0;
}

}  // namespace teleaid::app
