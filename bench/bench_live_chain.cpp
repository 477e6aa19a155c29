// The live pipeline's cost per frame, single thread, as the nodelets run it:
// a 1920 x 1080 bgr8 sensor_msgs/Image -> cv_bridge copy -> the vehicle's marker -> canopy
// extraction (auto mode) where the scan reaches -> the virtual scan -> sensor_msgs/LaserScan ->
// one Localizer::update
// (amcl's update policy: the filter updates when the robot moved update_min_d).
//
// The stream is the benchmark image (bench/make_bench_input.py, 0.026 m/px) resampled to the
// paper's stream resolution (0.0157 m/px), the frame following a robot driving 1 m/s at 30 Hz
// along a free line near the map's centre, back and forth, with the vehicle's marker drawn at
// the frame's centre; the filter tracks it on the canopy map of the whole benchmark image with
// the default parameters. Reported: ms per frame, each stage's share of it, and the share of
// one core at 30 frames per second. Baselines in the same run: the BGR -> HSV conversion of one
// frame, and the chain with the whole frame extracted (arg 0: what extracting only the scan's
// window saves).
//
//   bench_live_chain --image IMAGE.png [--resolution 0.026] [benchmark flags]
#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <string>

#include "bench_input.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/vehicle_detector.h"
#include "canopy_mcl/virtual_scanner.h"
#include "ros_conversions.h"

using namespace canopy_mcl;

namespace {
constexpr double kStreamResolution = 0.0157;  // m/px, the paper's low-altitude stream
constexpr int kWidth = 1920, kHeight = 1080;
constexpr double kRate = 30.0, kSpeed = 1.0;  // frames per second, m/s
constexpr int kLegFrames = 90;                // frames before the robot turns back (3 m)

cv::Mat g_stream;       // the benchmark image at the stream's resolution
CanopyMap g_map;        // of the benchmark image at its own resolution
double g_map_resolution = 0.026;
mrpt::math::TPose2D g_start;
cv::Scalar g_marker;    // BGR of the vehicle's marker

// A map pose whose line +3 m in x stays clear of canopies by 1 m (the robot drives in an aisle).
mrpt::math::TPose2D freeLine(const cv::Mat& mask, double res) {
  const int clear = static_cast<int>(1.0 / res), length = static_cast<int>(kLegFrames * kSpeed / kRate / res);
  for (int dy = 0; dy < mask.rows / 2 - clear; dy += 5)
    for (int dx = 0; dx < mask.cols / 2 - clear - length; dx += 5) {
      const int u = mask.cols / 2 + dx, v = mask.rows / 2 + dy;
      if (cv::countNonZero(mask(cv::Rect(u - clear, v - clear, length + 2 * clear, 2 * clear))) == 0)
        return {(u + 0.5) * res, (mask.rows - v - 0.5) * res, 0.0};
    }
  return {mask.cols * res / 2, mask.rows * res / 2, 0.0};
}

// The frame seen with the robot at map pose `p`: the stream image around it, the marker drawn.
sensor_msgs::Image frameAt(const mrpt::math::TPose2D& p) {
  const double u = p.x / kStreamResolution, v = g_stream.rows - p.y / kStreamResolution;
  const cv::Rect r(static_cast<int>(u) - kWidth / 2, static_cast<int>(v) - kHeight / 2, kWidth, kHeight);
  cv::Mat frame(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Rect inside = r & cv::Rect(0, 0, g_stream.cols, g_stream.rows);
  g_stream(inside).copyTo(frame(inside - r.tl()));
  cv::circle(frame, {kWidth / 2, kHeight / 2}, static_cast<int>(0.25 / kStreamResolution), g_marker, -1);
  sensor_msgs::Image msg;
  msg.height = kHeight, msg.width = kWidth, msg.encoding = "bgr8", msg.step = kWidth * 3;
  msg.data.assign(frame.data, frame.data + frame.total() * 3);
  return msg;
}

using Clock = std::chrono::steady_clock;
double since(Clock::time_point& t) {
  const auto now = Clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}
}  // namespace

static void BM_Baseline_BgrToHsv_1920x1080(benchmark::State& state) {
  cv::Mat bgr, hsv;
  std::string error;
  imageToBgr(frameAt(g_start), bgr, error);
  for (auto _ : state) {
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    benchmark::DoNotOptimize(hsv.data);
  }
}
BENCHMARK(BM_Baseline_BgrToHsv_1920x1080)->Unit(benchmark::kMillisecond);

static void BM_LiveChain_1920x1080(benchmark::State& state) {
  const bool whole_frame = state.range(0) == 0;  // the baseline: the whole frame extracted
  LocalizerParams lp;
  Localizer loc(g_map, lp);
  loc.setPose(g_start, Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal());
  const CanopyExtractorParams ep;  // the nodelet's defaults: auto mode
  const VehicleDetectorParams vp;
  const VirtualScanner scanner;
  double convert = 0, extract = 0, vehicle = 0, scan_s = 0, filter = 0;
  int frame = 0, updates = 0;
  for (auto _ : state) {
    const int leg = frame / kLegFrames, k = frame % kLegFrames;
    const double along = (leg % 2 == 0 ? k : kLegFrames - k) * kSpeed / kRate;
    const mrpt::math::TPose2D pose{g_start.x + along, g_start.y, 0.0};
    ++frame;
    state.PauseTiming();
    const sensor_msgs::Image msg = frameAt(pose);
    state.ResumeTiming();
    auto t = Clock::now();
    cv::Mat bgr;
    std::string error;
    imageToBgr(msg, bgr, error);
    convert += since(t);
    const auto v = detectVehicle(bgr, vp);
    vehicle += since(t);
    VirtualScan vs = scanner.invalidScan();
    if (v) {  // as VirtualScanNodelet: canopies only where the scan reaches (arg 1)
      const double reach_px = (scanner.params().range_max + kScanWindowMarginM) / kStreamResolution;
      const CanopyExtraction extraction = whole_frame ? extractCanopies(bgr, kStreamResolution, ep)
                                                      : extractCanopiesAround(bgr, v->pixel, reach_px,
                                                                              kStreamResolution, ep);
      extract += since(t);
      vs = scanner.scan(extraction.mask, v->pixel, kStreamResolution);
    }
    std_msgs::Header header;
    header.frame_id = "base_link";
    const sensor_msgs::LaserScan ls = toLaserScan(vs, header);
    scan_s += since(t);
    const UpdateReport r = loc.update(pose, toScan(ls));
    updates += r.updated;
    filter += since(t);
    benchmark::DoNotOptimize(r);
  }
  const double n = static_cast<double>(state.iterations());
  const double total = convert + extract + vehicle + scan_s + filter;
  state.counters["share_of_core_30Hz"] = benchmark::Counter(total / n * kRate);
  state.counters["convert_ms"] = 1e3 * convert / n;
  state.counters["extract_ms"] = 1e3 * extract / n;
  state.counters["vehicle_ms"] = 1e3 * vehicle / n;
  state.counters["scan_ms"] = 1e3 * scan_s / n;
  state.counters["filter_ms"] = 1e3 * filter / n;
  state.SetLabel(std::string(whole_frame ? "whole frame extracted" : "scan window extracted") + ", " +
                 std::to_string(updates) + " filter updates in " + std::to_string(frame) + " frames, " +
                 std::to_string(loc.estimate().particles) + " particles at the end");
}
BENCHMARK(BM_LiveChain_1920x1080)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

int main(int argc, char** argv) {
  bench::Input in;
  if (!bench::parseInput(argc, argv, "bench_live_chain", in)) return 2;
  g_map_resolution = in.resolution;
  const CanopyExtraction whole = extractCanopies(in.image, g_map_resolution);
  g_map = buildCanopyMap(whole.mask, g_map_resolution);
  g_start = freeLine(whole.mask, g_map_resolution);
  cv::resize(in.image, g_stream, cv::Size(), g_map_resolution / kStreamResolution, g_map_resolution / kStreamResolution,
             cv::INTER_LINEAR);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(110, 230, 230)), bgr;  // inside the detector's default band
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  g_marker = cv::Scalar(c[0], c[1], c[2]);
  int bargc = static_cast<int>(in.benchmark_args.size());
  benchmark::Initialize(&bargc, in.benchmark_args.data());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
