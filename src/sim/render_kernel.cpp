// The synthetic cameras' shared kernel (render_kernel.hpp).
#include "teleaid/sim/render_kernel.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <stdexcept>
#include <string>

#include "teleaid/sim/rng.hpp"

namespace teleaid {

void require_camera_sized(const CameraModel& camera, const MutableImageView& out, const char* who) {
    if (out.data == nullptr || out.width != camera.width || out.height != camera.height || out.stride < camera.width)
        throw std::invalid_argument(std::string(who) + ": output must be camera.width x camera.height");
}

PixelRays::PixelRays(const CameraModel& camera)
    : width(std::max(camera.width, 0)), height(std::max(camera.height, 0)) {  // the renderers reject 0
    const int W = width, H = height;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    centres.assign(2 * static_cast<std::size_t>(W) * H, nan);
    corners.assign(2 * static_cast<std::size_t>(W + 1) * (H + 1), nan);
    Eigen::Vector2d xy;
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i)
            if (camera.normalized_from_pixel(Eigen::Vector2d(i, j), xy) && xy.allFinite()) {
                const std::size_t k = 2 * (static_cast<std::size_t>(j) * W + i);
                centres[k] = static_cast<float>(xy.x());
                centres[k + 1] = static_cast<float>(xy.y());
            }
    for (int j = 0; j <= H; ++j)
        for (int i = 0; i <= W; ++i)
            if (camera.normalized_from_pixel(Eigen::Vector2d(i - 0.5, j - 0.5), xy) && xy.allFinite()) {
                const std::size_t k = 2 * (static_cast<std::size_t>(j) * (W + 1) + i);
                corners[k] = static_cast<float>(xy.x());
                corners[k + 1] = static_cast<float>(xy.y());
            }
}

void defocus_gaussian(float* img, int W, int H, double sigma_px, int max_radius_px, float* tmp, float* line) {
    const int max_radius = std::clamp(max_radius_px, 0, kMaxDefocusRadiusPx);
    const double sigma = std::min(sigma_px, max_radius / 3.0);
    if (!(sigma >= 0.05)) return;
    int rad = std::min(max_radius, static_cast<int>(std::ceil(3.0 * sigma)));
    while (rad > 0 && std::exp(-0.5 * rad * rad / (sigma * sigma)) < 1e-9) --rad;
    if (rad == 0) return;
    std::array<float, 2 * kMaxDefocusRadiusPx + 1> w{};
    double wsum = 0.0;
    for (int k = -rad; k <= rad; ++k) wsum += std::exp(-0.5 * k * k / (sigma * sigma));
    for (int k = -rad; k <= rad; ++k)
        w[static_cast<std::size_t>(k + rad)] = static_cast<float>(std::exp(-0.5 * k * k / (sigma * sigma)) / wsum);
    // Horizontal: img → tmp, through a clamped, padded line.
    for (int j = 0; j < H; ++j) {
        const float* src = img + static_cast<std::size_t>(j) * W;
        for (int k = 0; k < rad; ++k) line[k] = src[0];
        std::copy(src, src + W, line + rad);
        for (int k = 0; k < rad; ++k) line[rad + W + k] = src[W - 1];
        float* dst = tmp + static_cast<std::size_t>(j) * W;
        for (int i = 0; i < W; ++i) {
            float acc = 0.0f;
            for (int k = 0; k <= 2 * rad; ++k) acc += w[static_cast<std::size_t>(k)] * line[i + k];
            dst[i] = acc;
        }
    }
    // Vertical: tmp → img.
    for (int j = 0; j < H; ++j) {
        float* dst = img + static_cast<std::size_t>(j) * W;
        std::fill(dst, dst + W, 0.0f);
        for (int k = -rad; k <= rad; ++k) {
            const float* src = tmp + static_cast<std::size_t>(std::clamp(j + k, 0, H - 1)) * W;
            const float wk = w[static_cast<std::size_t>(k + rad)];
            for (int i = 0; i < W; ++i) dst[i] += wk * src[i];
        }
    }
}

void quantize_with_noise(const float* radiance, double noise_sigma, std::uint64_t seed, MutableImageView out) {
    const int W = out.width, H = out.height;
    const bool noisy = noise_sigma > 0.0;
    Rng noise(derive_seed(seed, 2));
    for (int j = 0; j < H; ++j) {
        const float* src = radiance + static_cast<std::size_t>(j) * W;
        std::uint8_t* dst = out.row(j);
        for (int i = 0; i < W; ++i) {
            double v = src[i];
            if (noisy) v += noise_sigma * noise.gaussian();
            v = std::isnan(v) ? 0.0 : std::floor(v + 0.5);
            dst[i] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
        }
    }
}

}  // namespace teleaid
