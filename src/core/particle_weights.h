// The particle set as MRPT's filter holds it (a pose and a log weight each), and the arithmetic on its weights that
// every step shares: the linear weights, the normalisation of the log weights, amcl's degeneracy test. Each runs
// block by block (particle_blocks.h): the same bits on any number of threads.
#pragma once

#include <mrpt/poses/CPosePDFParticles.h>

#include <vector>

namespace canopy_mcl {

using Particles = mrpt::poses::CPosePDFParticles::CParticleList;

// The weights a scan updates: linear (the largest 1), and their sum. Beam skipping and the fit read them.
struct PriorWeights {
  std::vector<double> w;
  double total = 0;
};

// Linear weights exp(log_w - max log_w) (the largest is 1), into `w`, on `threads` threads; returns their sum.
double linearWeights(const Particles& ps, std::vector<double>& w, int threads = 1);

// Subtracts the largest log weight from each (the largest is then 0), as MRPT's normalizeWeights: on weights
// already normalised it changes no bit.
void normaliseLogWeights(Particles& ps, int threads = 1);

// amcl's test for selective resampling: the effective sample size below half the particles. `w`: scratch.
bool weightsDegenerate(const Particles& ps, std::vector<double>& w);

}  // namespace canopy_mcl
