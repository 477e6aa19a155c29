// Perception benchmarks (Google Benchmark), single thread: virtual scan, canopy extraction and
// canopy map building on a 4000 x 3000 synthetic orchard image (bench/make_bench_input.py).
//
//   bench_perception --image IMAGE.png [--resolution 0.026] [benchmark flags]
//
// Baselines run in the same process: BGR->HSV conversion of the same image (the first step any
// colour-based extraction pays) and one contour pass over the mask (the first step of a map).
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "bench_input.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/virtual_scanner.h"

using namespace canopy_mcl;

namespace {
cv::Mat g_image, g_mask;
double g_resolution = 0.026;
std::vector<cv::Point2d> g_origins;  // free pixels spread over the image

void prepare() {
  g_mask = extractCanopies(g_image, g_resolution).mask;
  cv::RNG rng(7);
  while (g_origins.size() < 512) {
    const cv::Point2d p(rng.uniform(300, g_mask.cols - 300), rng.uniform(300, g_mask.rows - 300));
    if (!g_mask.at<uint8_t>(static_cast<int>(p.y), static_cast<int>(p.x))) g_origins.push_back(p);
  }
}
}  // namespace

static void BM_VirtualScan_360beams_250px(benchmark::State& state) {
  VirtualScanParams p;  // 360 beams, 3..250 px at 0.026 m/px
  p.range_min = 3 * g_resolution;
  p.range_max = 250 * g_resolution;
  const VirtualScanner scanner(p);
  size_t i = 0;
  for (auto _ : state) {
    VirtualScan s = scanner.scan(g_mask, g_origins[i++ % g_origins.size()], g_resolution);
    benchmark::DoNotOptimize(s.ranges.data());
  }
}
BENCHMARK(BM_VirtualScan_360beams_250px)->Unit(benchmark::kMicrosecond);

static void BM_Baseline_BgrToHsv(benchmark::State& state) {
  cv::Mat hsv;
  for (auto _ : state) {
    cv::cvtColor(g_image, hsv, cv::COLOR_BGR2HSV);
    benchmark::DoNotOptimize(hsv.data);
  }
}
BENCHMARK(BM_Baseline_BgrToHsv)->Unit(benchmark::kMillisecond);

static void BM_ExtractCanopies(benchmark::State& state) {
  CanopyExtractorParams p;
  p.mode = state.range(0) == 0 ? ExtractionMode::kPaper : ExtractionMode::kAuto;
  state.SetLabel(toString(p.mode));
  for (auto _ : state) {
    CanopyExtraction r = extractCanopies(g_image, g_resolution, p);
    benchmark::DoNotOptimize(r.mask.data);
  }
}
BENCHMARK(BM_ExtractCanopies)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void BM_Baseline_FindContours(benchmark::State& state) {
  for (auto _ : state) {
    cv::Mat work = g_mask.clone();
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(work, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    benchmark::DoNotOptimize(contours.data());
  }
}
BENCHMARK(BM_Baseline_FindContours)->Unit(benchmark::kMillisecond);

static void BM_BuildCanopyMap(benchmark::State& state) {
  for (auto _ : state) {
    CanopyMap m = buildCanopyMap(g_mask, g_resolution);
    benchmark::DoNotOptimize(m.image.data);
  }
}
BENCHMARK(BM_BuildCanopyMap)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  bench::Input in;
  if (!bench::parseInput(argc, argv, "bench_perception", in)) return 2;
  g_image = in.image;
  g_resolution = in.resolution;
  prepare();
  int n = static_cast<int>(in.benchmark_args.size());
  benchmark::Initialize(&n, in.benchmark_args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
