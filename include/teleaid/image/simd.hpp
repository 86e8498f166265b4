// Which vector instructions the pixel loops use: SSE2 on x86-64, NEON on aarch64, else scalar.
//
// Intrinsics per architecture, not one source in GCC vector extensions: the row runs rest on
// turning 64 byte compares into a 64-bit mask, one instruction on SSE2 (movemask) and a sequence
// of its own on NEON (bit weights and pairwise adds), for which vector extensions have no
// operation; one portable source would emulate it on both. The SSE2 loops stay as they were
// measured; each NEON loop takes the same steps with NEON's own instructions, and the tests
// compare both with the scalar path.
#pragma once

#if defined(__SSE2__)
#include <emmintrin.h>
#define TELEAID_SIMD_SSE2 1
#elif defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#define TELEAID_SIMD_NEON 1
#endif

namespace teleaid {

#if defined(TELEAID_SIMD_SSE2)
inline constexpr const char* kSimdInstructions = "sse2";
#elif defined(TELEAID_SIMD_NEON)
inline constexpr const char* kSimdInstructions = "neon";
#else
inline constexpr const char* kSimdInstructions = "none";
#endif

}  // namespace teleaid
