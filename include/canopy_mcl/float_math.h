// Float math of the filter's per-particle loops: the log of each particle's weight (1 + the sum
// of a scan's p^3 terms, a float sum) and the sine and cosine of each particle's step heading.
// Cephes' algorithms (a polynomial after an exact range reduction), one value at a time or a
// whole array 8 at a time with AVX2 where the CPU has it (beam_sum::usesAvx2): glibc's logf and
// sincosf, one call per particle, are a visible share of a filter update, the vector versions
// a fraction of it. Every version does the same float operations in the same
// order (no fused multiply-add: -ffp-contract=off), so a filter run gives the same bits on
// every CPU. Errors against the exact values: log under 2.4e-7 relative, sine and cosine under
// 1e-7 absolute for |x| <= 8 (a heading plus a step's bearing).
#pragma once

namespace canopy_mcl {

// x must be positive, finite and normal (a weight is >= 1); other inputs give garbage.
float logPositive(float x);
// out[i] = logPositive(x[i]) for i < n.
void logPositive(const float* x, float* out, int n);

// s = sin x, c = cos x, for finite |x| below about 8000 (the reduction's exact range).
void sinCos(float x, float& s, float& c);
// sinCos(x[i], s[i], c[i]) for i < n.
void sinCos(const float* x, float* s, float* c, int n);

}  // namespace canopy_mcl
