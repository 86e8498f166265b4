// Grey video → packed pixels, the bulk of every frame's work.
#include <cstring>

#include "teleaid/display/compositor.hpp"
#include "teleaid/image/simd.hpp"

namespace teleaid {

#if defined(TELEAID_SIMD_SSE2) || defined(TELEAID_SIMD_NEON)
namespace {
std::uint32_t field_mask(ColourField f) { return f.length > 0 ? ((1u << f.length) - 1u) << f.offset : 0u; }
}  // namespace
#endif

GreyConverter::GreyConverter(const PixelFormat& format) : format_(format) {
    for (int g = 0; g < 256; ++g) {
        const auto v = static_cast<std::uint8_t>(g);
        lut_[g] = pack_colour(format, Rgb{v, v, v});
    }
#if defined(TELEAID_SIMD_SSE2) || defined(TELEAID_SIMD_NEON)
    const bool bytes = format.red.length == 8 && format.green.length == 8 && format.blue.length == 8 &&
                       format.red.offset % 8 == 0 && format.green.offset % 8 == 0 && format.blue.offset % 8 == 0;
    vector_32_ = format.bytes_per_pixel == 4 && bytes;
    // Fields inside the 16 bits and at most 8 bits wide, for which convert()'s shifts and the check
    // below are defined.
    vector_16_ = format.bytes_per_pixel == 2;
    for (const ColourField f : {format.red, format.green, format.blue})
        if (f.length > 8 || f.offset + f.length > 16) vector_16_ = false;
    // The vector paths compute what the table holds; make sure, value by value.
    const std::uint32_t mask = field_mask(format.red) | field_mask(format.green) | field_mask(format.blue);
    const std::uint32_t alpha = pack_colour(format, Rgb{0, 0, 0});
    for (int g = 0; g < 256 && (vector_32_ || vector_16_); ++g) {
        if (vector_32_ && (((std::uint32_t(g) * 0x01010101u) & mask) | alpha) != lut_[g]) vector_32_ = false;
        if (vector_16_) {
            std::uint32_t v = alpha;
            for (const ColourField f : {format.red, format.green, format.blue})
                v |= (std::uint32_t(g) >> (8 - f.length)) << f.offset;
            if ((v & 0xFFFFu) != lut_[g]) vector_16_ = false;
        }
    }
#endif
}

void GreyConverter::convert_scalar(const std::uint8_t* grey, std::uint8_t* out, int n) const {
    switch (format_.bytes_per_pixel) {
        case 4:
            for (int i = 0; i < n; ++i) std::memcpy(out + 4 * i, &lut_[grey[i]], 4);
            break;
        case 2:
            for (int i = 0; i < n; ++i) {
                const auto v = static_cast<std::uint16_t>(lut_[grey[i]]);
                std::memcpy(out + 2 * i, &v, 2);
            }
            break;
        default:
            for (int i = 0; i < n; ++i) store_pixel(out + 3 * i, 3, lut_[grey[i]]);
            break;
    }
}

void GreyConverter::convert(const std::uint8_t* grey, std::uint8_t* out, int n) const {
    int i = 0;
#if defined(TELEAID_SIMD_SSE2)
    if (vector_32_) {
        const std::uint32_t mask = field_mask(format_.red) | field_mask(format_.green) | field_mask(format_.blue);
        const __m128i m = _mm_set1_epi32(static_cast<int>(mask));
        const __m128i a = _mm_set1_epi32(static_cast<int>(pack_colour(format_, Rgb{0, 0, 0})));
        for (; i + 16 <= n; i += 16) {
            const __m128i g = _mm_loadu_si128(reinterpret_cast<const __m128i*>(grey + i));
            const __m128i lo = _mm_unpacklo_epi8(g, g), hi = _mm_unpackhi_epi8(g, g);
            auto* o = reinterpret_cast<__m128i*>(out + 4 * i);
            _mm_storeu_si128(o + 0, _mm_or_si128(_mm_and_si128(_mm_unpacklo_epi16(lo, lo), m), a));
            _mm_storeu_si128(o + 1, _mm_or_si128(_mm_and_si128(_mm_unpackhi_epi16(lo, lo), m), a));
            _mm_storeu_si128(o + 2, _mm_or_si128(_mm_and_si128(_mm_unpacklo_epi16(hi, hi), m), a));
            _mm_storeu_si128(o + 3, _mm_or_si128(_mm_and_si128(_mm_unpackhi_epi16(hi, hi), m), a));
        }
    } else if (vector_16_) {
        const __m128i zero = _mm_setzero_si128();
        const __m128i a = _mm_set1_epi16(static_cast<short>(pack_colour(format_, Rgb{0, 0, 0}) & 0xFFFF));
        const ColourField f[3] = {format_.red, format_.green, format_.blue};
        __m128i down[3], up[3];
        for (int c = 0; c < 3; ++c) {
            down[c] = _mm_cvtsi32_si128(8 - f[c].length);
            up[c] = _mm_cvtsi32_si128(f[c].offset);
        }
        auto pack = [&](__m128i g16) {
            __m128i v = a;
            for (int c = 0; c < 3; ++c) v = _mm_or_si128(v, _mm_sll_epi16(_mm_srl_epi16(g16, down[c]), up[c]));
            return v;
        };
        for (; i + 16 <= n; i += 16) {
            const __m128i g = _mm_loadu_si128(reinterpret_cast<const __m128i*>(grey + i));
            auto* o = reinterpret_cast<__m128i*>(out + 2 * i);
            _mm_storeu_si128(o + 0, pack(_mm_unpacklo_epi8(g, zero)));
            _mm_storeu_si128(o + 1, pack(_mm_unpackhi_epi8(g, zero)));
        }
    }
#elif defined(TELEAID_SIMD_NEON)
    // The SSE2 loops above, instruction for instruction.
    if (vector_32_) {
        const std::uint32_t mask = field_mask(format_.red) | field_mask(format_.green) | field_mask(format_.blue);
        const uint32x4_t m = vdupq_n_u32(mask);
        const uint32x4_t a = vdupq_n_u32(pack_colour(format_, Rgb{0, 0, 0}));
        auto pixels = [&](uint16x8_t g4) {
            return vreinterpretq_u8_u32(vorrq_u32(vandq_u32(vreinterpretq_u32_u16(g4), m), a));
        };
        for (; i + 16 <= n; i += 16) {
            const uint8x16_t g = vld1q_u8(grey + i);
            const uint16x8_t lo = vreinterpretq_u16_u8(vzip1q_u8(g, g)), hi = vreinterpretq_u16_u8(vzip2q_u8(g, g));
            std::uint8_t* o = out + 4 * i;
            vst1q_u8(o + 0, pixels(vzip1q_u16(lo, lo)));
            vst1q_u8(o + 16, pixels(vzip2q_u16(lo, lo)));
            vst1q_u8(o + 32, pixels(vzip1q_u16(hi, hi)));
            vst1q_u8(o + 48, pixels(vzip2q_u16(hi, hi)));
        }
    } else if (vector_16_) {
        const uint16x8_t a = vdupq_n_u16(static_cast<std::uint16_t>(pack_colour(format_, Rgb{0, 0, 0}) & 0xFFFF));
        const ColourField f[3] = {format_.red, format_.green, format_.blue};
        int16x8_t down[3], up[3];  // vshlq shifts right by a negative count
        for (int c = 0; c < 3; ++c) {
            down[c] = vdupq_n_s16(static_cast<std::int16_t>(f[c].length - 8));
            up[c] = vdupq_n_s16(static_cast<std::int16_t>(f[c].offset));
        }
        auto pack = [&](uint16x8_t g16) {
            uint16x8_t v = a;
            for (int c = 0; c < 3; ++c) v = vorrq_u16(v, vshlq_u16(vshlq_u16(g16, down[c]), up[c]));
            return vreinterpretq_u8_u16(v);
        };
        for (; i + 16 <= n; i += 16) {
            const uint8x16_t g = vld1q_u8(grey + i);
            std::uint8_t* o = out + 2 * i;
            vst1q_u8(o + 0, pack(vmovl_u8(vget_low_u8(g))));
            vst1q_u8(o + 16, pack(vmovl_high_u8(g)));
        }
    }
#endif
    convert_scalar(grey + i, out + static_cast<std::ptrdiff_t>(i) * format_.bytes_per_pixel, n - i);
}

void GreyConverter::convert_scaled(const std::uint8_t* grey, std::uint8_t* out, int skip, int n, int scale) const {
    if (scale <= 1) {
        convert(grey + skip, out, n);
        return;
    }
    int u = skip / scale, phase = skip % scale;
    const int bpp = format_.bytes_per_pixel;
    for (int j = 0; j < n; ++j) {
        const std::uint32_t v = lut_[grey[u]];
        if (bpp == 4)
            std::memcpy(out + 4 * j, &v, 4);
        else
            store_pixel(out + static_cast<std::ptrdiff_t>(j) * bpp, bpp, v);
        if (++phase == scale) {
            phase = 0;
            ++u;
        }
    }
}

}  // namespace teleaid
