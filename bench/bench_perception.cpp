// Perception benchmarks (Google Benchmark), single thread: virtual scan, canopy extraction and
// canopy map building on a 4000 x 3000 synthetic orchard image (bench/make_bench_input.py).
//
//   bench_perception --image IMAGE.png [--resolution 0.026] [benchmark flags]
//
// Baselines run in the same process: BGR->HSV conversion of the same image (the first step any
// colour-based extraction pays) and one contour pass over the mask (the first step of a map).
// The camera front end (camera_scan.h) on 1920 x 1080 frames of the default flight profile's
// camera over the same image, its crowns raised, beside BGR->HSV of such a frame: a UAV's
// stream at 10 Hz costs ten of them a second.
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
#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/camera_scan.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/virtual_scanner.h"

using namespace canopy_mcl;

namespace {
cv::Mat g_image, g_mask;
double g_resolution = 0.026;
std::vector<cv::Point2d> g_origins;  // free pixels spread over the image

// Frames of a camera over the image: the default flight profile's camera 25 m up, tilted 3
// degrees, the vehicle (a free point) 300 px right of the frame's centre.
struct CameraFrame {
  cv::Mat bgr;
  CameraPose pose;
  cv::Point2d vehicle_px;
  double heading;
};
std::vector<CameraFrame> g_frames;
const PinholeCamera& flightCamera() {
  static const PinholeCamera camera = PinholeCamera::withFieldOfView(1920, 1080, 80 * M_PI / 180, {-0.1, 0, 0, 0, 0});
  return camera;
}

void prepareFrames() {
  TopViewWorld world;
  world.bgr = g_image;
  world.metres_per_pixel = g_resolution;
  world.corner = {0.5 * g_resolution, (g_image.rows - 0.5) * g_resolution};
  cv::Mat dist;
  cv::distanceTransform(g_mask, dist, cv::DIST_L2, 5);
  world.height = cv::Mat::zeros(g_mask.size(), CV_32FC1);
  world.height.setTo(0);
  cv::Mat dome = 1.2f + cv::min(dist * static_cast<float>(g_resolution), 2.8f);  // crowns 1.2-4 m
  dome.copyTo(world.height, g_mask);
  prepareWorld(world);
  const PinholeCamera& camera = flightCamera();
  const ViewRenderer renderer(camera);
  const cv::Point2d off(camera.K(0, 2) + 300, camera.K(1, 2));
  for (size_t i = 0; i < 8; ++i) {
    const cv::Point2d o = g_origins[i * 37 % g_origins.size()];
    const double x = (o.x + 0.5) * g_resolution, y = (g_image.rows - o.y - 0.5) * g_resolution;
    CameraPose pose = nadirCamera(0, 0, 25, 0.3 * i, 3 * M_PI / 180, 0);
    const auto g = groundPoint(camera, pose, off, 0);
    pose.position = cv::Vec3d(x - g->x, y - g->y, 25);
    g_frames.push_back({renderer.render(world, pose), pose, off, 0.2 * i});
  }
}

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

static void BM_CameraScan_1920x1080(benchmark::State& state) {
  const VirtualScanner scanner;
  const CanopyExtractorParams extractor;
  size_t i = 0;
  for (auto _ : state) {
    const CameraFrame& f = g_frames[i++ % g_frames.size()];
    VirtualScan s = cameraScan(f.bgr, flightCamera(), f.pose, f.vehicle_px, f.heading, g_resolution,
                               ReliefPlanes{}, extractor, scanner);
    benchmark::DoNotOptimize(s.ranges.data());
  }
}
BENCHMARK(BM_CameraScan_1920x1080)->Unit(benchmark::kMillisecond);

static void BM_Baseline_BgrToHsv_1920x1080(benchmark::State& state) {
  cv::Mat hsv;
  for (auto _ : state) {
    cv::cvtColor(g_frames[0].bgr, hsv, cv::COLOR_BGR2HSV);
    benchmark::DoNotOptimize(hsv.data);
  }
}
BENCHMARK(BM_Baseline_BgrToHsv_1920x1080)->Unit(benchmark::kMillisecond);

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
  prepareFrames();
  int n = static_cast<int>(in.benchmark_args.size());
  benchmark::Initialize(&n, in.benchmark_args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
