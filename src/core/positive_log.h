// The natural log of the particles' weights (1 + the sum of a scan's p^3 terms, a float sum):
// Cephes' logf (a degree-8 polynomial, relative error under 2e-7 against std::log), one
// particle at a time, or a whole block of them 8 at a time with AVX2 where the CPU has it
// (beam_sum::usesAvx2). glibc's logf was 7 % of a 5000-particle update, one call per particle;
// the vector version takes a fifth of its time. Every version does the same float operations
// in the same order (no fused multiply-add: -ffp-contract=off), so a filter run gives the same
// bits on every CPU.
#pragma once

namespace canopy_mcl {

// x must be positive, finite and normal (a weight is >= 1); other inputs give garbage.
float logPositive(float x);
// out[i] = logPositive(x[i]) for i < n.
void logPositive(const float* x, float* out, int n);

}  // namespace canopy_mcl
