// Filter update benchmarks (Google Benchmark), single thread: one Localizer::update (motion,
// measurement and, when due, KLD resampling) at a fixed particle count, on the canopy map of the
// benchmark image (bench/make_bench_input.py), tracking a robot in an aisle.
//
//   bench_localizer --image IMAGE.png [--resolution 0.026] [benchmark flags]
//
// Arguments: particles, laser model (0 amcl-style field, 1 MRPT lmLikelihoodField_Thrun),
// resampling (0 never: weight update only, 1 every update with our KLD resampler, 2 every update
// with MRPT's KLD step), threads (LocalizerParams::threads). Times are wall-clock (UseRealTime):
// with 2 threads, CPU time would count both. Baselines in the same run: MRPT's likelihood and MRPT's KLD step at the
// same settings. amcl resamples every 2nd update (resample_interval).
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>
#include <iostream>
#include <memory>
#include <random>
#include <string>

#include "beam_sum.h"
#include "bench_input.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/particle_clusters.h"
#include "canopy_mcl/virtual_scanner.h"

using namespace canopy_mcl;

namespace {
CanopyMap g_map, g_trunk_map;
cv::Mat g_mask, g_trunk_mask;
double g_resolution = 0.026;
mrpt::math::TPose2D g_start, g_trunk_start;

// A free pixel near the map's centre, clear of canopies by 1.5 m around.
mrpt::math::TPose2D freeStart() {
  const int r = static_cast<int>(1.5 / g_resolution);
  for (int dy = 0; dy < g_mask.rows / 2; dy += 5)
    for (int dx = 0; dx < g_mask.cols / 2; dx += 5) {
      const int u = g_mask.cols / 2 + dx, v = g_mask.rows / 2 + dy;
      if (cv::countNonZero(g_mask(cv::Rect(u - r, v - r, 2 * r, 2 * r))) == 0)
        return {(u + 0.5) * g_resolution, (g_mask.rows - v - 0.5) * g_resolution, 0.0};
    }
  return {g_mask.cols * g_resolution / 2, g_mask.rows * g_resolution / 2, 0};
}

// A free place near the map's centre from where a scan of `mask` hits at least `hits` of its
// 360 beams (a campaign's trunks scans: 11-12, median).
mrpt::math::TPose2D placeSeeing(const cv::Mat& mask, int hits) {
  const VirtualScanner scanner;
  for (int dy = 0; dy < mask.rows / 2; dy += 13)
    for (int dx = 0; dx < mask.cols / 2; dx += 13) {
      const int u = mask.cols / 2 + dx, v = mask.rows / 2 + dy;
      if (g_mask.at<uint8_t>(v, u)) continue;
      const VirtualScan s = scanner.scan(mask, {u + 0.0, v + 0.0}, g_resolution);
      int n = 0;
      for (float r : s.ranges) n += std::isfinite(r) && r < s.range_max;
      if (n >= hits) return {(u + 0.5) * g_resolution, (mask.rows - v - 0.5) * g_resolution, 0.0};
    }
  return g_start;
}

// The trunks instance's kind of map: a disc of the paper's mean trunk radius (0.129 m,
// experiments/trunks.py) at each canopy's centroid.
cv::Mat trunkMask(const cv::Mat& canopies, double resolution) {
  cv::Mat labels, stats, centroids, out = cv::Mat::zeros(canopies.size(), CV_8UC1);
  const int n = cv::connectedComponentsWithStats(canopies, labels, stats, centroids);
  const int radius = std::max(1, static_cast<int>(std::lround(0.129 / resolution)));
  for (int i = 1; i < n; ++i)
    cv::circle(out, {static_cast<int>(std::lround(centroids.at<double>(i, 0))),
                     static_cast<int>(std::lround(centroids.at<double>(i, 1)))}, radius, 255, cv::FILLED);
  return out;
}
}  // namespace

static void BM_FilterUpdate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  LocalizerParams p;
  p.min_particles = p.max_particles = n;
  p.laser.max_beams = 60;
  p.laser_model = state.range(1) == 0 ? LaserModel::kLikelihoodField : LaserModel::kMrptLikelihoodField;
  p.resample_interval = state.range(2) == 0 ? 1 << 30 : 1;
  p.resampler = state.range(2) == 2 ? KldResampler::kMrpt : KldResampler::kAmcl;
  p.recovery_alpha_slow = 0;  // no random particles: a fixed count
  p.threads = static_cast<int>(state.range(3));
  Localizer loc(g_map, p);
  loc.setPose(g_start, Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal());
  const VirtualScanner scanner;
  const double u = g_start.x / g_resolution - 0.5, v = g_map.height() - g_start.y / g_resolution - 0.5;
  const VirtualScan s = scanner.scan(g_mask, {u, v}, g_resolution);
  const Scan scan{s.ranges, s.angle_min, s.angle_increment, s.range_max};
  loc.update(g_start, scan, true);
  double dx = 0;
  for (auto _ : state) {
    dx = dx > 0 ? 0 : 0.01;  // back and forth by 1 cm: the map stays the same
    UpdateReport r = loc.update({g_start.x + dx, g_start.y, 0}, scan, true);
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(state.range(1) == 0 ? "amcl field" : "MRPT field") +
                 (state.range(2) == 0 ? ", weight only"
                                      : state.range(2) == 1 ? ", KLD resampling (ours)"
                                                            : ", KLD resampling (MRPT's)") + ", " +
                 std::to_string(loc.estimate().particles) + " particles, " + std::to_string(p.threads) +
                 " thread(s)");
}
BENCHMARK(BM_FilterUpdate)
    ->Args({5000, 0, 0, 1})->Args({5000, 1, 0, 1})->Args({5000, 0, 1, 1})->Args({5000, 0, 2, 1})
    ->Args({1000, 0, 0, 1})->Args({1000, 0, 1, 1})->Args({20000, 0, 0, 1})->Args({20000, 0, 1, 1})
    ->Args({20000, 0, 0, 2})->Args({5000, 0, 0, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// The laser model's inner loop alone: weight() of 5000 poses (the scan's beams prepared once),
// with the plain sum (first arg 0, the baseline) or the AVX2 one (1); the poses around the start
// (second arg 0: a tracking filter, the field in cache) or uniform over the map (1: a global
// search, a cache miss per beam).
static void BM_ScanWeight(benchmark::State& state) {
  const bool avx2 = beam_sum::useAvx2(state.range(0) == 1);
  const bool spread = state.range(1) == 1;
  const LikelihoodField field(g_map);
  const VirtualScanner scanner;
  const double u = g_start.x / g_resolution - 0.5, v = g_map.height() - g_start.y / g_resolution - 0.5;
  const VirtualScan s = scanner.scan(g_mask, {u, v}, g_resolution);
  const PreparedBeams beams = field.prepare(selectBeams(s.ranges, s.angle_min, s.angle_increment, s.range_max, 60));
  std::vector<mrpt::math::TPose2D> poses;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01;
  const double w = g_map.width() * g_resolution, h = g_map.height() * g_resolution;
  for (int i = 0; i < 5000; ++i)
    poses.push_back(spread ? mrpt::math::TPose2D(w * u01(rng), h * u01(rng), 2 * M_PI * u01(rng))
                           : mrpt::math::TPose2D(g_start.x + 0.1 * n01(rng), g_start.y + 0.1 * n01(rng), 0.05 * n01(rng)));
  for (auto _ : state) {
    double sum = 0;
    for (const auto& p : poses) sum += field.weight(p, beams);
    benchmark::DoNotOptimize(sum);
  }
  beam_sum::useAvx2(true);
  state.SetLabel(std::string(avx2 ? "AVX2" : "plain") + ", 5000 poses " + (spread ? "over the map" : "together") +
                 " x " + std::to_string(beams.size()) + " beams");
}
BENCHMARK(BM_ScanWeight)->Args({0, 0})->Args({1, 0})->Args({1, 1})->Unit(benchmark::kMicrosecond);

// The estimate's clustering (ParticleClusterer, as amcl's pf_cluster_stats plus the dense
// cores): 20000 particles spread over the map (a global search, nearly one KLD bin each), with
// headings over +-pi (arg 1) or the paper's +-0.087 rad (arg 2: a few heading bins, so the
// occupied bins touch and join into sprawling clusters), or 5000 around one pose (a tracking
// filter: arg 0).
static void BM_Clusters(benchmark::State& state) {
  const bool spread = state.range(0) >= 1;
  const double heading = state.range(0) == 2 ? 0.087 : M_PI;
  const int n = spread ? 20000 : 5000;
  std::vector<mrpt::math::TPose2D> poses;
  std::vector<double> weights;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u01;
  std::normal_distribution<double> n01;
  const double w = g_map.width() * g_resolution, h = g_map.height() * g_resolution;
  for (int i = 0; i < n; ++i) {
    poses.push_back(spread ? mrpt::math::TPose2D(w * u01(rng), h * u01(rng), heading * (2 * u01(rng) - 1))
                           : mrpt::math::TPose2D(g_start.x + 0.3 * n01(rng), g_start.y + 0.3 * n01(rng), 0.1 * n01(rng)));
    weights.push_back(u01(rng));
  }
  ParticleClusterer clusterer(0.5, 10 * M_PI / 180);
  for (auto _ : state) benchmark::DoNotOptimize(clusterer.cluster(poses, weights).weight.size());
  state.SetLabel(std::to_string(n) + (!spread ? " particles around one pose"
                                      : heading < 1 ? " particles spread over the map, heading +-0.087"
                                                    : " particles spread over the map, heading +-pi"));
}
BENCHMARK(BM_Clusters)->Arg(1)->Arg(2)->Arg(0)->Unit(benchmark::kMicrosecond);

// A lost filter, where a campaign's trunks runs spend most of their time: 20000 particles, each
// resampling drawing 98 % of them at random over the map (as the recovery does once the fit
// drops; here search_random_share, with the recovery never started, keeps that share fixed),
// headings within the paper's +-0.087 rad. One iteration is what the offline runner does per
// update: Localizer::update (motion, weights, KLD resampling with the random draws; while
// searching it also reads the estimate, to see if the filter settled) and then estimate().
// Arguments: the map (0 the canopies', 1 the trunks': a disc of the paper's trunk radius at each
// canopy's centroid, scanned as the trunks instance is), and whether the likelihood sum skips
// the cells of the field's far blocks (1, as the filter does where the map is sparse; 0, the
// baseline: every beam reads its own cell; the same weights).
static void BM_LostFilter(benchmark::State& state) {
  const bool trunks = state.range(0) == 1;
  beam_sum::useFarBlocks(state.range(1) == 1);
  LocalizerParams p;
  p.max_particles = 20000;
  p.laser.max_beams = 60;
  p.search_random_share = 0.98;
  p.recovery_start_std = 1e-9;  // never settled (a spread under 1 nm): the share stays
  p.initial_heading_min = -0.087, p.initial_heading_max = 0.087;
  Localizer loc(trunks ? g_trunk_map : g_map, p);
  loc.restart(1);
  loc.globalLocalization();
  const VirtualScanner scanner;
  const mrpt::math::TPose2D start = trunks ? g_trunk_start : g_start;
  const double u = start.x / g_resolution - 0.5, v = g_map.height() - start.y / g_resolution - 0.5;
  const VirtualScan s = scanner.scan(trunks ? g_trunk_mask : g_mask, {u, v}, g_resolution);
  const Scan scan{s.ranges, s.angle_min, s.angle_increment, s.range_max};
  loc.update(start, scan, true);  // the global start's first scan
  int beams = 0;
  for (float r : s.ranges) beams += std::isfinite(r) && r < s.range_max;
  double dx = 0;
  int particles = 0;
  for (auto _ : state) {
    dx = dx > 0 ? 0 : 0.01;
    benchmark::DoNotOptimize(loc.update({start.x + dx, start.y, 0}, scan, true));
    particles = loc.estimate().particles;
  }
  beam_sum::useFarBlocks(true);
  state.SetLabel(std::string(trunks ? "trunks map" : "canopies map") + (state.range(1) ? "" : ", every cell read") +
                 ", " + std::to_string(beams) + " beams hit: " + std::to_string(particles) + " particles, 98 % drawn at random each update, update + estimate");
}
BENCHMARK(BM_LostFilter)->Args({0, 1})->Args({1, 1})->Args({1, 0})->Unit(benchmark::kMillisecond)->UseRealTime();

// The global start's first scan: the candidates weighed with it, the heaviest climbed, the
// particles drawn (Localizer::seededPoses), at the default 20000 particles (1 M candidates at
// most). Heading +-0.087 rad (arg 0: the paper's; candidates as dense as
// global_candidates_per_bin asks on this map, the fine weight alone) or +-pi (arg 1: capped,
// weighed coarse to fine, the fine weight too for the fit).
static void BM_GlobalStart(benchmark::State& state) {
  LocalizerParams p;
  const double heading = state.range(0) == 1 ? M_PI : 0.087;
  p.initial_heading_min = -heading, p.initial_heading_max = heading;
  Localizer loc(g_map, p);
  const VirtualScanner scanner;
  const double u = g_start.x / g_resolution - 0.5, v = g_map.height() - g_start.y / g_resolution - 0.5;
  const VirtualScan s = scanner.scan(g_mask, {u, v}, g_resolution);
  const Scan scan{s.ranges, s.angle_min, s.angle_increment, s.range_max};
  uint64_t seed = 0;
  for (auto _ : state) {
    state.PauseTiming();
    loc.restart(++seed);
    state.ResumeTiming();
    benchmark::DoNotOptimize(loc.update(g_start, scan, true));
  }
  state.SetLabel(std::string("heading +-") + (state.range(0) == 1 ? "pi" : "0.087") + ", " +
                 std::to_string(p.max_particles) + " particles");
}
BENCHMARK(BM_GlobalStart)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  bench::Input in;
  if (!bench::parseInput(argc, argv, "bench_localizer", in)) return 2;
  g_resolution = in.resolution;
  g_mask = extractCanopies(in.image, g_resolution).mask;
  g_map = buildCanopyMap(g_mask, g_resolution);
  g_start = freeStart();
  g_trunk_mask = trunkMask(g_mask, g_resolution);
  g_trunk_map = buildCanopyMap(g_trunk_mask, g_resolution);
  g_trunk_start = placeSeeing(g_trunk_mask, 12);
  int n = static_cast<int>(in.benchmark_args.size());
  benchmark::Initialize(&n, in.benchmark_args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
