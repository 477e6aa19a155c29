#include "canopy_mcl/float_math.h"

#include <cmath>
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
constexpr float kLogP[9] = {7.0376836292E-2f, -1.1514610310E-1f, 1.1676998740E-1f,
                            -1.2420140846E-1f, 1.4249322787E-1f, -1.6668057665E-1f,
                            2.0000714765E-1f, -2.4999993993E-1f, 3.3333331174E-1f};
constexpr float kLn2Low = -2.12194440e-4f, kLn2High = 0.693359375f;

// Cephes' single-precision sine and cosine (cephes/single/sinf.c, cosf.c): |x| = q pi/2 + r with
// r in [-pi/4, pi/4], pi/4 subtracted in three parts (exact products), then the polynomials of
// sin r and cos r, picked and signed by the quadrant q.
constexpr float kFourOverPi = 1.27323954473516f;
constexpr float kDP1 = 0.78515625f, kDP2 = 2.4187564849853515625e-4f, kDP3 = 3.77489497744594108e-8f;
constexpr float kSinP[3] = {-1.9515295891E-4f, 8.3321608736E-3f, -1.6666654611E-1f};
constexpr float kCosP[3] = {2.443315711809948E-005f, -1.388731625493765E-003f, 4.166664568298827E-002f};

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
    __m256 y = _mm256_set1_ps(kLogP[0]);
    for (int k = 1; k < 9; ++k) y = _mm256_add_ps(_mm256_mul_ps(y, m), _mm256_set1_ps(kLogP[k]));
    y = _mm256_mul_ps(_mm256_mul_ps(y, m), z);
    const __m256 fe = _mm256_cvtepi32_ps(e);
    y = _mm256_add_ps(y, _mm256_mul_ps(_mm256_set1_ps(kLn2Low), fe));
    y = _mm256_add_ps(y, _mm256_mul_ps(_mm256_set1_ps(-0.5f), z));
    const __m256 r = _mm256_add_ps(_mm256_add_ps(m, y), _mm256_mul_ps(_mm256_set1_ps(kLn2High), fe));
    _mm256_storeu_ps(out + i, r);
  }
  for (; i < n; ++i) out[i] = logPositive(x[i]);
}

// The same steps as sinCos(float, ...), 8 lanes at a time; a sign is flipped by its bit, as
// negation does.
__attribute__((target("avx2"))) void sinCosAvx2(const float* x, float* s, float* c, int n) {
  const __m256 sign = _mm256_set1_ps(-0.0f);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 v = _mm256_loadu_ps(x + i);
    const __m256 negative = _mm256_and_ps(v, sign);
    const __m256 a = _mm256_andnot_ps(sign, v);
    const __m256i j = _mm256_and_si256(
        _mm256_add_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(a, _mm256_set1_ps(kFourOverPi))), _mm256_set1_epi32(1)),
        _mm256_set1_epi32(~1));
    const __m256 y = _mm256_cvtepi32_ps(j);
    const __m256 r = _mm256_sub_ps(_mm256_sub_ps(_mm256_sub_ps(a, _mm256_mul_ps(y, _mm256_set1_ps(kDP1))),
                                                 _mm256_mul_ps(y, _mm256_set1_ps(kDP2))),
                                   _mm256_mul_ps(y, _mm256_set1_ps(kDP3)));
    const __m256 z = _mm256_mul_ps(r, r);
    __m256 pc = _mm256_set1_ps(kCosP[0]);
    pc = _mm256_add_ps(_mm256_mul_ps(pc, z), _mm256_set1_ps(kCosP[1]));
    pc = _mm256_add_ps(_mm256_mul_ps(pc, z), _mm256_set1_ps(kCosP[2]));
    pc = _mm256_mul_ps(_mm256_mul_ps(pc, z), z);
    pc = _mm256_add_ps(_mm256_sub_ps(pc, _mm256_mul_ps(_mm256_set1_ps(0.5f), z)), _mm256_set1_ps(1.0f));
    __m256 ps = _mm256_set1_ps(kSinP[0]);
    ps = _mm256_add_ps(_mm256_mul_ps(ps, z), _mm256_set1_ps(kSinP[1]));
    ps = _mm256_add_ps(_mm256_mul_ps(ps, z), _mm256_set1_ps(kSinP[2]));
    ps = _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(ps, z), r), r);
    // quadrant q = (j / 2) mod 4: bit 1 of j swaps the polynomials, bit 2 flips the sine's sign,
    // bits 1 and 2 differing flip the cosine's
    const __m256i swap = _mm256_cmpeq_epi32(_mm256_and_si256(j, _mm256_set1_epi32(2)), _mm256_set1_epi32(2));
    const __m256 sw = _mm256_castsi256_ps(swap);
    const __m256 sin_sign = _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_and_si256(j, _mm256_set1_epi32(4)), 29));
    const __m256 cos_sign = _mm256_castsi256_ps(
        _mm256_slli_epi32(_mm256_and_si256(_mm256_xor_si256(j, _mm256_slli_epi32(j, 1)), _mm256_set1_epi32(4)), 29));
    const __m256 sv = _mm256_xor_ps(_mm256_xor_ps(_mm256_blendv_ps(ps, pc, sw), sin_sign), negative);
    const __m256 cv = _mm256_xor_ps(_mm256_blendv_ps(pc, ps, sw), cos_sign);
    _mm256_storeu_ps(s + i, sv);
    _mm256_storeu_ps(c + i, cv);
  }
  for (; i < n; ++i) sinCos(x[i], s[i], c[i]);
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
  float y = kLogP[0];
  for (int k = 1; k < 9; ++k) y = y * m + kLogP[k];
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

void sinCos(float x, float& s, float& c) {
  const bool negative = std::signbit(x);
  const float a = std::fabs(x);
  const int j = (static_cast<int>(a * kFourOverPi) + 1) & ~1;  // even: |x| ~ (j / 2) pi/2
  const float y = static_cast<float>(j);
  const float r = ((a - y * kDP1) - y * kDP2) - y * kDP3;
  const float z = r * r;
  float pc = kCosP[0];
  pc = pc * z + kCosP[1];
  pc = pc * z + kCosP[2];
  pc = (pc * z) * z;
  pc = (pc - 0.5f * z) + 1.0f;  // cos r
  float ps = kSinP[0];
  ps = ps * z + kSinP[1];
  ps = ps * z + kSinP[2];
  ps = (ps * z) * r + r;  // sin r
  // sin(q pi/2 + r), cos(q pi/2 + r) for the quadrant q = (j / 2) mod 4
  const bool swap = (j & 2) != 0;  // q odd
  float sv = swap ? pc : ps, cv = swap ? ps : pc;
  if ((j & 4) != 0) sv = -sv;                  // q = 2, 3
  if (((j ^ (j << 1)) & 4) != 0) cv = -cv;     // q = 1, 2
  s = negative ? -sv : sv;
  c = cv;
}

void sinCos(const float* x, float* s, float* c, int n) {
#ifdef CANOPY_MCL_X86
  if (beam_sum::usesAvx2()) return sinCosAvx2(x, s, c, n);
#endif
  for (int i = 0; i < n; ++i) sinCos(x[i], s[i], c[i]);
}

}  // namespace canopy_mcl
