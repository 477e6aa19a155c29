// The particle set in fixed blocks for parallel work (LocalizerParams::threads): particle i is in
// block i / kParticleBlock whatever the thread count, and each block draws from its own random
// stream, so a run gives the same bits on one thread or eight.
#pragma once

#include <algorithm>
#include <cstddef>

namespace canopy_mcl {

constexpr size_t kParticleBlock = 512;

inline size_t particleBlocks(size_t particles) { return (particles + kParticleBlock - 1) / kParticleBlock; }

// f(block, begin, end) for every block of `particles`, on `threads` threads (OpenMP, a static
// schedule; one thread: a plain loop). f must not throw.
template <class F>
void forEachBlock(size_t particles, int threads, F&& f) {
  const long blocks = static_cast<long>(particleBlocks(particles));
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1 && blocks > 1)
  for (long b = 0; b < blocks; ++b) {
    const size_t begin = static_cast<size_t>(b) * kParticleBlock;
    f(static_cast<size_t>(b), begin, std::min(particles, begin + kParticleBlock));
  }
}

}  // namespace canopy_mcl
