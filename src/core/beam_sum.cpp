#include "beam_sum.h"

#include <atomic>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define CANOPY_MCL_X86 1
#endif

namespace canopy_mcl::beam_sum {
namespace {

// The lanes of the sum. The loads are plain ones: AVX2's gathers are slower on the CPUs we
// measured (bench_localizer).
struct Lanes {
  // named, not an array: the compiler keeps them in registers
  float a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;

  // Beams i..i+m-1 (i a multiple of 8, m <= 8) at cell[0..m); -1 is `outside` when kChecked.
  template <bool kChecked>
  inline void add(const Field& f, const float* t, const int* cell, int m) {
    auto term = [&](int j) { return kChecked && cell[j] < 0 ? t[f.outside] : t[f.q[cell[j]]]; };
    if (m == 8) {
      a0 += term(0), a1 += term(1), a2 += term(2), a3 += term(3);
      a4 += term(4), a5 += term(5), a6 += term(6), a7 += term(7);
      return;
    }
    if (m > 0) a0 += term(0);
    if (m > 1) a1 += term(1);
    if (m > 2) a2 += term(2);
    if (m > 3) a3 += term(3);
    if (m > 4) a4 += term(4);
    if (m > 5) a5 += term(5);
    if (m > 6) a6 += term(6);
  }
  inline float total() const { return ((a0 + a1) + (a2 + a3)) + ((a4 + a5) + (a6 + a7)); }
};

// The cells of beams i..i+m-1, written out as the AVX2 version computes them (no fused
// multiply-add: -ffp-contract=off); -1 beyond the field when kChecked.
template <bool kChecked>
inline void cellsPlain(const Field& f, const Beams& b, const Sensor& at, int i, int m, int* cell) {
  for (int j = 0; j < m; ++j) {
    const float fc = at.pc + (at.c * b.col[i + j] - at.s * b.row[i + j]);
    const float fr = at.pr + (at.s * b.col[i + j] + at.c * b.row[i + j]);
    cell[j] = kChecked && !(fc >= 0 && fr >= 0 && fc < f.stride && fr < f.rows)
                  ? -1
                  : static_cast<int>(fr) * f.stride + static_cast<int>(fc);
  }
}

template <bool kChecked>
float sumPlain(const Field& f, const Beams& b, const Sensor& at, const float* t) {
  Lanes lanes;
  int cell[8];
  for (int i = 0; i < b.n; i += 8) {
    const int m = b.n - i < 8 ? b.n - i : 8;
    cellsPlain<kChecked>(f, b, at, i, m, cell);
    lanes.add<kChecked>(f, t, cell, m);
  }
  return lanes.total();
}

#ifdef CANOPY_MCL_X86
// The cells of beams i..i+7 (b.col and b.row are padded to a multiple of 8).
__attribute__((target("avx2"))) inline void cells8Avx2(const Field& f, const Beams& b, const Sensor& at, int i,
                                                       int* cell) {
  const __m256 x = _mm256_loadu_ps(b.col + i), y = _mm256_loadu_ps(b.row + i);
  const __m256 c = _mm256_set1_ps(at.c), s = _mm256_set1_ps(at.s);
  const __m256 fc = _mm256_add_ps(_mm256_set1_ps(at.pc), _mm256_sub_ps(_mm256_mul_ps(c, x), _mm256_mul_ps(s, y)));
  const __m256 fr = _mm256_add_ps(_mm256_set1_ps(at.pr), _mm256_add_ps(_mm256_mul_ps(s, x), _mm256_mul_ps(c, y)));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(cell),
                      _mm256_add_epi32(_mm256_mullo_epi32(_mm256_cvttps_epi32(fr), _mm256_set1_epi32(f.stride)),
                                       _mm256_cvttps_epi32(fc)));
}

// Each 8 cells summed as soon as they are computed (faster than all cells first: the cells stay
// in registers), taken out of the vector through registers rather than memory.
__attribute__((target("avx2"))) float sumAvx2(const Field& f, const Beams& b, const Sensor& at, const float* t) {
  Lanes lanes;
  const __m256 c = _mm256_set1_ps(at.c), s = _mm256_set1_ps(at.s);
  const __m256 pc = _mm256_set1_ps(at.pc), pr = _mm256_set1_ps(at.pr);
  const __m256i stride = _mm256_set1_epi32(f.stride), far_stride = _mm256_set1_epi32(f.far_stride);
  const __m256i low5 = _mm256_set1_epi32(31), one = _mm256_set1_epi32(1);
  for (int i = 0; i < b.n; i += 8) {
    const __m256 x = _mm256_loadu_ps(b.col + i), y = _mm256_loadu_ps(b.row + i);
    const __m256 fc = _mm256_add_ps(pc, _mm256_sub_ps(_mm256_mul_ps(c, x), _mm256_mul_ps(s, y)));
    const __m256 fr = _mm256_add_ps(pr, _mm256_add_ps(_mm256_mul_ps(s, x), _mm256_mul_ps(c, y)));
    const __m256i ir = _mm256_cvttps_epi32(fr), ic = _mm256_cvttps_epi32(fc);
    __m256i v = _mm256_add_epi32(_mm256_mullo_epi32(ir, stride), ic);
    if (f.far) {  // the block's bit (one gather: faster here than 8 loads), and cell 0 where it is set
      const __m256i bit = _mm256_add_epi32(_mm256_mullo_epi32(_mm256_srli_epi32(ir, kFarShift), far_stride),
                                           _mm256_srli_epi32(ic, kFarShift));
      const __m256i word = _mm256_i32gather_epi32(reinterpret_cast<const int*>(f.far), _mm256_srli_epi32(bit, 5), 4);
      const __m256i set = _mm256_and_si256(_mm256_srlv_epi32(word, _mm256_and_si256(bit, low5)), one);
      v = _mm256_andnot_si256(_mm256_cmpeq_epi32(set, one), v);
    }
    const __m128i lo = _mm256_castsi256_si128(v), hi = _mm256_extracti128_si256(v, 1);
    const uint64_t c01 = static_cast<uint64_t>(_mm_cvtsi128_si64(lo));
    const uint64_t c23 = static_cast<uint64_t>(_mm_extract_epi64(lo, 1));
    const uint64_t c45 = static_cast<uint64_t>(_mm_cvtsi128_si64(hi));
    const uint64_t c67 = static_cast<uint64_t>(_mm_extract_epi64(hi, 1));
    const int cell[8] = {static_cast<int>(c01), static_cast<int>(c01 >> 32), static_cast<int>(c23),
                         static_cast<int>(c23 >> 32), static_cast<int>(c45), static_cast<int>(c45 >> 32),
                         static_cast<int>(c67), static_cast<int>(c67 >> 32)};
    lanes.add<false>(f, t, cell, b.n - i < 8 ? b.n - i : 8);
  }
  return lanes.total();
}

__attribute__((target("avx2"))) void cellsAvx2(const Field& f, const Beams& b, const Sensor& at, int first,
                                               int count, int* cell) {
  for (int j = 0; j < count; j += 8) cells8Avx2(f, b, at, first + j, cell + j);
}

bool cpuHasAvx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}

std::atomic<bool> g_avx2{cpuHasAvx2()};
#else
std::atomic<bool> g_avx2{false};
#endif

std::atomic<bool> g_far_blocks{true};

}  // namespace

bool usesAvx2() { return g_avx2.load(std::memory_order_relaxed); }

bool usesFarBlocks() { return g_far_blocks.load(std::memory_order_relaxed); }

void useFarBlocks(bool yes) { g_far_blocks = yes; }

bool useAvx2(bool yes) {
#ifdef CANOPY_MCL_X86
  g_avx2 = yes && cpuHasAvx2();
#endif
  return usesAvx2();
}

float sumInside(const Field& f, const Beams& b, const Sensor& at, const float* t) {
#ifdef CANOPY_MCL_X86
  if (usesAvx2()) return sumAvx2(f, b, at, t);
#endif
  return sumPlain<false>(f, b, at, t);
}

float sumChecked(const Field& f, const Beams& b, const Sensor& at, const float* t) {
  return sumPlain<true>(f, b, at, t);
}

void cellsInside(const Field& f, const Beams& b, const Sensor& at, int first, int count, int* cell) {
#ifdef CANOPY_MCL_X86
  if (usesAvx2()) return cellsAvx2(f, b, at, first, count, cell);
#endif
  cellsPlain<false>(f, b, at, first, count, cell);
}

void cellsChecked(const Field& f, const Beams& b, const Sensor& at, int first, int count, int* cell) {
  cellsPlain<true>(f, b, at, first, count, cell);
}

}  // namespace canopy_mcl::beam_sum
