#include "positive_log.h"

#include <cstdint>
#include <cstring>

#include "beam_sum.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define CANOPY_MCL_X86 1
#endif

namespace canopy_mcl {
namespace {

// Cephes' single-precision log (cephes/single/logf.c): x = m 2^e with m in [sqrt(1/2), sqrt(2)),
// log(m) from a polynomial in m - 1, e ln 2 added in two parts (ln 2 = 0.693359375 - 2.12194440e-4
// to float precision).
constexpr float kSqrtHalf = 0.707106781186547524f;
constexpr float kP[9] = {7.0376836292E-2f, -1.1514610310E-1f, 1.1676998740E-1f,
                         -1.2420140846E-1f, 1.4249322787E-1f, -1.6668057665E-1f,
                         2.0000714765E-1f, -2.4999993993E-1f, 3.3333331174E-1f};
constexpr float kLn2Low = -2.12194440e-4f, kLn2High = 0.693359375f;

#ifdef CANOPY_MCL_X86
// The same steps as logPositive(float), 8 lanes at a time.
__attribute__((target("avx2"))) void logAvx2(const float* x, float* out, int n) {
  const __m256i mantissa = _mm256_set1_epi32(0x007fffff), half = _mm256_set1_epi32(0x3f000000);
  const __m256 one = _mm256_set1_ps(1.0f), sqrt_half = _mm256_set1_ps(kSqrtHalf);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256i bits = _mm256_castps_si256(_mm256_loadu_ps(x + i));
    __m256i e = _mm256_sub_epi32(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(126));
    __m256 m = _mm256_castsi256_ps(_mm256_or_si256(_mm256_and_si256(bits, mantissa), half));
    const __m256 small = _mm256_cmp_ps(m, sqrt_half, _CMP_LT_OQ);
    e = _mm256_add_epi32(e, _mm256_castps_si256(small));  // all ones: -1
    m = _mm256_blendv_ps(_mm256_sub_ps(m, one), _mm256_sub_ps(_mm256_add_ps(m, m), one), small);
    const __m256 z = _mm256_mul_ps(m, m);
    __m256 y = _mm256_set1_ps(kP[0]);
    for (int k = 1; k < 9; ++k) y = _mm256_add_ps(_mm256_mul_ps(y, m), _mm256_set1_ps(kP[k]));
    y = _mm256_mul_ps(_mm256_mul_ps(y, m), z);
    const __m256 fe = _mm256_cvtepi32_ps(e);
    y = _mm256_add_ps(y, _mm256_mul_ps(_mm256_set1_ps(kLn2Low), fe));
    y = _mm256_add_ps(y, _mm256_mul_ps(_mm256_set1_ps(-0.5f), z));
    const __m256 r = _mm256_add_ps(_mm256_add_ps(m, y), _mm256_mul_ps(_mm256_set1_ps(kLn2High), fe));
    _mm256_storeu_ps(out + i, r);
  }
  for (; i < n; ++i) out[i] = logPositive(x[i]);
}
#endif

}  // namespace

float logPositive(float x) {
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  int e = static_cast<int>(bits >> 23) - 126;
  bits = (bits & 0x007fffffu) | 0x3f000000u;
  float m;
  std::memcpy(&m, &bits, sizeof m);
  if (m < kSqrtHalf) {
    e -= 1;
    m = (m + m) - 1.0f;
  } else {
    m = m - 1.0f;
  }
  const float z = m * m;
  float y = kP[0];
  for (int k = 1; k < 9; ++k) y = y * m + kP[k];
  y = (y * m) * z;
  const float fe = static_cast<float>(e);
  y = y + kLn2Low * fe;
  y = y + -0.5f * z;
  return (m + y) + kLn2High * fe;
}

void logPositive(const float* x, float* out, int n) {
#ifdef CANOPY_MCL_X86
  if (beam_sum::usesAvx2()) return logAvx2(x, out, n);
#endif
  for (int i = 0; i < n; ++i) out[i] = logPositive(x[i]);
}

}  // namespace canopy_mcl
