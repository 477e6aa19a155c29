#include "particle_weights.h"

#include "particle_blocks.h"

#include <algorithm>
#include <cmath>

namespace canopy_mcl {

double linearWeights(const Particles& ps, std::vector<double>& w, int threads) {
  const size_t blocks = particleBlocks(ps.size());
  std::vector<double> block(blocks), block_min(blocks);  // per block: the log weights' range, then the sum
  forEachBlock(ps.size(), threads, [&](size_t b, size_t begin, size_t end) {
    double m = -INFINITY, lo = INFINITY;
    for (auto it = ps.begin() + begin, stop = ps.begin() + end; it != stop; ++it)
      m = std::max(m, it->log_w), lo = std::min(lo, it->log_w);
    block[b] = m, block_min[b] = lo;
  });
  double max_log = -INFINITY, min_log = INFINITY;
  for (size_t b = 0; b < blocks; ++b) max_log = std::max(max_log, block[b]), min_log = std::min(min_log, block_min[b]);
  w.resize(ps.size());
  if (min_log == max_log && std::isfinite(max_log)) {
    // All equal (a resampled set, which the estimate and the next update's prior read): every
    // weight exp(0) = 1 exactly, and n ones sum to n exactly in any order, so no expf pass.
    std::fill(w.begin(), w.end(), 1.0);
    return static_cast<double>(ps.size());
  }
  forEachBlock(ps.size(), threads, [&](size_t b, size_t begin, size_t end) {
    auto it = ps.begin() + begin;
    double sum = 0;
    for (size_t i = begin; i < end; ++i, ++it) {
      // expf: a weight needs no more than a float's 7 digits, and it is faster than exp; below
      // e^-104 it is 0 (and its underflow path is slow)
      const double d = it->log_w - max_log;
      w[i] = d < -104 ? 0.0 : std::exp(static_cast<float>(d));
      sum += w[i];
    }
    block[b] = sum;
  });
  double total = 0;  // block by block: the same sum on any number of threads
  for (size_t b = 0; b < blocks; ++b) total += block[b];
  return total;
}

void normaliseLogWeights(Particles& ps, int threads) {
  const size_t blocks = particleBlocks(ps.size());
  std::vector<double> block_max(blocks);
  forEachBlock(ps.size(), threads, [&](size_t b, size_t begin, size_t end) {
    double m = -INFINITY;
    for (auto it = ps.begin() + begin, stop = ps.begin() + end; it != stop; ++it) m = std::max(m, it->log_w);
    block_max[b] = m;
  });
  double max_log = -INFINITY;
  for (size_t b = 0; b < blocks; ++b) max_log = std::max(max_log, block_max[b]);
  forEachBlock(ps.size(), threads, [&](size_t, size_t begin, size_t end) {
    for (auto it = ps.begin() + begin, stop = ps.begin() + end; it != stop; ++it) it->log_w -= max_log;
  });
}

bool weightsDegenerate(const Particles& ps, std::vector<double>& w) {
  linearWeights(ps, w);
  double sum = 0, sum_sq = 0;
  for (double v : w) sum += v, sum_sq += v * v;
  return sum_sq > 0 && sum * sum / sum_sq < 0.5 * static_cast<double>(w.size());
}

}  // namespace canopy_mcl
