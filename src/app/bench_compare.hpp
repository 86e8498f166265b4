// Side by side (bench only, optional at build time): the same frames through teleaid's
// full-image search (the ACQUIRE state, single-threaded) and through AprilTag 3, each finding
// its own marker in one scene: the synthetic camera renders the five-CCC card at the home pose
// and an AprilTag (tag36h11, id 0) is drawn on the same plane just below the card, with the
// same perspective, lens distortion and sensor noise. Reports per-frame times and the ratio.
//
// Compiled where libapriltag-dev's headers are found, and the library is opened with dlopen()
// when the bench runs: the teleaid executable never links it, so the service does not depend
// on it. OpenCV's ArUco is not compared: libopencv-dev is not installed on the bench machine
// (it is large).
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "bench_stats.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/png_writer.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/vision/detector.hpp"

#if __has_include(<apriltag/apriltag.h>) && __has_include(<dlfcn.h>)
#define TELEAID_BENCH_APRILTAG 1
#include <dlfcn.h>
extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}
#endif

namespace teleaid::bench {

#ifdef TELEAID_BENCH_APRILTAG
namespace compare_detail {

// Draws the tag image (`cells`×`cells` grey cells, a white quiet zone of one more cell around
// it) as a square of `side_mm` centred at `centre` on the target's plane, by area sampling
// (4×4 per pixel) through the camera model, then adds noise of `noise_sigma`.
inline void draw_tag(MutableImageView out, const CameraModel& cam, const Transform& T_camera_target,
                     const image_u8_t& tag, double side_mm, const Eigen::Vector2d& centre, double white, double black,
                     double noise_sigma, std::uint64_t seed) {
    const int cells = tag.width + 2;  // quiet zone
    const double cell_mm = side_mm / tag.width;
    const double half = 0.5 * cells * cell_mm;
    // Bounding box of the quiet zone's corners in the image (a margin for the lens's curvature).
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (double sx : {-1.0, 1.0})
        for (double sy : {-1.0, 1.0}) {
            const Eigen::Vector3d p =
                T_camera_target * Eigen::Vector3d(centre.x() + sx * half, centre.y() + sy * half, 0.0);
            if (p.z() <= 0.0) return;
            const Eigen::Vector2d uv = cam.project(p);
            u0 = std::min(u0, uv.x());
            v0 = std::min(v0, uv.y());
            u1 = std::max(u1, uv.x());
            v1 = std::max(v1, uv.y());
        }
    const int x0 = std::max(0, static_cast<int>(std::floor(u0)) - 3),
              y0 = std::max(0, static_cast<int>(std::floor(v0)) - 3);
    const int x1 = std::min(out.width - 1, static_cast<int>(std::ceil(u1)) + 3);
    const int y1 = std::min(out.height - 1, static_cast<int>(std::ceil(v1)) + 3);
    const Eigen::Matrix3d R = T_camera_target.linear();
    const Eigen::Vector3d t = T_camera_target.translation(), n = R.col(2);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, noise_sigma);
    constexpr int kSub = 4;
    for (int y = y0; y <= y1; ++y) {
        std::uint8_t* row = out.row(y);
        for (int x = x0; x <= x1; ++x) {
            double sum = 0.0;
            int inside = 0;
            for (int sy = 0; sy < kSub; ++sy)
                for (int sx = 0; sx < kSub; ++sx) {
                    Eigen::Vector2d xy;
                    const Eigen::Vector2d uv(x - 0.5 + (sx + 0.5) / kSub, y - 0.5 + (sy + 0.5) / kSub);
                    if (!cam.normalized_from_pixel(uv, xy)) continue;
                    const Eigen::Vector3d ray(xy.x(), xy.y(), 1.0);
                    const double s = n.dot(t) / n.dot(ray);
                    const Eigen::Vector3d q = R.transpose() * (s * ray - t);  // on the target plane
                    const int cx = static_cast<int>(std::floor((q.x() - centre.x() + half) / cell_mm));
                    const int cy = static_cast<int>(std::floor((q.y() - centre.y() + half) / cell_mm));
                    if (cx < 0 || cy < 0 || cx >= cells || cy >= cells) continue;
                    ++inside;
                    const bool in_tag = cx >= 1 && cy >= 1 && cx <= tag.width && cy <= tag.height;
                    const double reflect = in_tag ? tag.buf[(cy - 1) * tag.stride + (cx - 1)] / 255.0 : 1.0;
                    sum += black + (white - black) * reflect;
                }
            if (inside == 0) continue;
            // Partly covered pixels keep the scene behind in proportion.
            const double cover = static_cast<double>(inside) / (kSub * kSub);
            const double v = cover * (sum / inside) + (1.0 - cover) * row[x] + noise(rng);
            row[x] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        }
    }
}

// The few AprilTag functions the comparison calls, looked up in libapriltag.so.3.
struct AprilTagLibrary {
    void* handle = nullptr;
    apriltag_detector_t* (*detector_create)() = nullptr;
    void (*add_family_bits)(apriltag_detector_t*, apriltag_family_t*, int) = nullptr;
    zarray_t* (*detect)(apriltag_detector_t*, image_u8_t*) = nullptr;
    void (*detections_destroy)(zarray_t*) = nullptr;
    void (*detector_destroy)(apriltag_detector_t*) = nullptr;
    apriltag_family_t* (*family_create)() = nullptr;
    void (*family_destroy)(apriltag_family_t*) = nullptr;
    image_u8_t* (*to_image)(apriltag_family_t*, int) = nullptr;

    // Empty on success, else why not.
    std::string open() {
        handle = dlopen("libapriltag.so.3", RTLD_NOW | RTLD_LOCAL);
        if (!handle) return std::string("dlopen: ") + dlerror();
        const auto sym = [&](auto& fn, const char* name) {
            fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(dlsym(handle, name));
            return fn != nullptr;
        };
        if (!sym(detector_create, "apriltag_detector_create") ||
            !sym(add_family_bits, "apriltag_detector_add_family_bits") || !sym(detect, "apriltag_detector_detect") ||
            !sym(detections_destroy, "apriltag_detections_destroy") ||
            !sym(detector_destroy, "apriltag_detector_destroy") || !sym(family_create, "tag36h11_create") ||
            !sym(family_destroy, "tag36h11_destroy") || !sym(to_image, "apriltag_to_image"))
            return "libapriltag.so.3 lacks a function the bench calls";
        return "";
    }
    ~AprilTagLibrary() {
        if (handle) dlclose(handle);
    }
};

inline double now_us() {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The comparison's frames: the card at the home pose and tag 0 of `family` on the same plane,
// as high as the card's CCC rectangle is tall, centred below the card; frame k's noise seeds
// from k.
inline std::vector<Image> render_card_and_tag(const Config& config, AprilTagLibrary& lib, apriltag_family_t* family,
                                              int frames) {
    SyntheticRenderer renderer(config.camera, config.target);
    image_u8_t* tag = lib.to_image(family, 0);
    const TargetModel& tm = config.target;
    const double rect_h = std::abs(tm.points_mm[3].y() - tm.points_mm[0].y());
    const double side_mm = 0.8 * rect_h;
    const double cell_mm = side_mm / tag->width;
    const Eigen::Vector2d centre(
        0.0, tm.points_mm[3].y() + tm.ring_outer_radius_mm() + 18.0 * rect_h / 63.0 + 0.5 * side_mm + cell_mm);
    std::vector<Image> images;
    for (int k = 0; k < frames; ++k) {
        SceneParams scene;
        scene.T_camera_target = Trajectory::home_pose();
        scene.noise_sigma = config.source.noise_sigma;
        scene.blur_sigma_px = 0.5;
        scene.seed = 1000 + static_cast<std::uint64_t>(k);
        Image img(config.camera.width, config.camera.height);
        (void)renderer.render(scene, img.mutable_view());
        draw_tag(img.mutable_view(), config.camera, scene.T_camera_target, *tag, side_mm, centre,
                 scene.black_level + scene.white_level * 0.95, scene.black_level + scene.white_level * 0.08,
                 config.source.noise_sigma, 77 + static_cast<std::uint64_t>(k));
        images.push_back(std::move(img));
    }
    // image_u8_destroy() is in libapriltag-utils in Debian's split; the image is two callocs.
    std::free(tag->buf);
    std::free(tag);
    return images;
}

// AprilTag's two settings compared: full resolution and decimated by 2.
constexpr float kDecimates[2] = {1.0f, 2.0f};

// Each detector's time per frame and the frames on which it found its marker.
struct DetectorTimes {
    std::vector<double> teleaid_us, april_us[2];
    int teleaid_found = 0, april_found[2] = {0, 0};
};

// Both detectors on each frame in turn, so a change in the machine's load hits both alike; the
// first pass fills caches and scratch buffers and is not timed.
inline DetectorTimes time_both_detectors(const Config& config, AprilTagLibrary& lib, apriltag_family_t* family,
                                         const std::vector<Image>& images) {
    Detector detector(config.camera, config.target, config.detector);
    apriltag_detector_t* tds[2];
    for (int i = 0; i < 2; ++i) {
        tds[i] = lib.detector_create();
        lib.add_family_bits(tds[i], family, 2);  // apriltag_detector_add_family()'s default
        tds[i]->nthreads = 1;                    // teleaid's detector is single-threaded too
        tds[i]->quad_decimate = kDecimates[i];
    }
    DetectorTimes out;
    for (std::size_t k = 0; k <= images.size(); ++k) {
        const bool warm_up = k == 0;
        const Image& img = images[warm_up ? 0 : k - 1];
        double t0 = now_us();
        const bool found = detector.detect(img.view()).found;
        double dt = now_us() - t0;
        if (!warm_up) {
            out.teleaid_us.push_back(dt);
            out.teleaid_found += found;
        }
        for (int i = 0; i < 2; ++i) {
            image_u8_t im{img.width(), img.height(), img.width(), const_cast<std::uint8_t*>(img.data())};
            t0 = now_us();
            zarray_t* detections = lib.detect(tds[i], &im);
            dt = now_us() - t0;
            bool seen = false;
            for (int d = 0; d < zarray_size(detections); ++d) {
                apriltag_detection_t* det = nullptr;
                zarray_get(detections, d, &det);
                seen = seen || det->id == 0;
            }
            lib.detections_destroy(detections);
            if (warm_up) continue;
            out.april_us[i].push_back(dt);
            out.april_found[i] += seen;
        }
    }
    for (apriltag_detector_t* td : tds) lib.detector_destroy(td);
    return out;
}

inline std::string compared_json(int frames, const DetectorTimes& times) {
    const Summary teleaid = summarise(times.teleaid_us);
    std::string out = "{\"available\": true, \"frames\": " + std::to_string(frames) +
                      ", \"teleaid_acquire_us\": " + summary_json(teleaid) +
                      ", \"teleaid_found\": " + std::to_string(times.teleaid_found) + ", \"apriltag_tag36h11\": {";
    for (int i = 0; i < 2; ++i) {
        const Summary a = summarise(times.april_us[i]);
        out += std::string(i ? ", " : "") + "\"decimate" + std::to_string(static_cast<int>(kDecimates[i])) +
               "\": {\"us\": " + summary_json(a) + ", \"found\": " + std::to_string(times.april_found[i]) +
               ", \"ratio_p50\": " + json_number(a.p50 / teleaid.p50, 2) + "}";
    }
    return out + "}, \"aruco\": \"not compared: libopencv-dev is not installed\"}";
}

}  // namespace compare_detail
#endif

inline bool compare_available() {
#ifdef TELEAID_BENCH_APRILTAG
    return true;
#else
    return false;
#endif
}

// Renders `frames` frames with the camera and target of `config` and times both detectors on
// them, in turn. Returns the JSON object for the summary's "compare" key; `image_path`, when
// given, receives the first frame (PNG) to look at.
inline std::string compare_json(const Config& config, int frames, const std::string& image_path = "") {
#ifndef TELEAID_BENCH_APRILTAG
    (void)config;
    (void)frames;
    (void)image_path;
    return "{\"available\": false, \"why\": \"built without libapriltag-dev's headers\", \"aruco\": "
           "\"not compared: libopencv-dev is not installed\"}";
#else
    using namespace compare_detail;
    AprilTagLibrary lib;
    if (std::string why = lib.open(); !why.empty()) {
        for (char& c : why)
            if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20) c = ' ';
        return "{\"available\": false, \"why\": \"" + why +
               "\", \"aruco\": \"not compared: libopencv-dev is not installed\"}";
    }
    apriltag_family_t* family = lib.family_create();
    const std::vector<Image> images = render_card_and_tag(config, lib, family, frames);
    const DetectorTimes times = time_both_detectors(config, lib, family, images);
    if (!image_path.empty() && !images.empty()) {
        if (Result<void> r = write_png_gray(image_path, images[0].view()); !r.ok())
            std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
    }
    lib.family_destroy(family);
    return compared_json(frames, times);
#endif
}

}  // namespace teleaid::bench
