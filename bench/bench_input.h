// Shared by the benchmark executables: the input image and Google Benchmark's own flags.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <malloc.h>

#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace canopy_mcl::bench {

struct Input {
  cv::Mat image;                  // BGR
  double resolution = 0.026;      // m/px
  std::vector<char*> benchmark_args;  // argv without our flags, for benchmark::Initialize
};

// Parses --image IMAGE [--resolution M_PER_PX]; prints a usage line and returns false when the
// image is missing or unreadable. Sets OpenCV to one thread (the targets are single-thread),
// keeps glibc's allocator thresholds fixed, and prints the image size and the machine's load
// average. glibc maps a large buffer afresh (and faults in its pages) or reuses heap memory
// depending on the largest buffer freed so far, so that whatever an earlier benchmark or
// prepare step freed used to move a later one's time by up to 20 % (paper-mode extraction,
// 83 or 98 ms, with code it does not run changed); with the thresholds fixed, large buffers
// are reused as a long-running nodelet's are, and two builds compare.
inline bool parseInput(int argc, char** argv, const char* tool, Input& in) {
  std::string path;
  in.benchmark_args = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--image") && i + 1 < argc) path = argv[++i];
    else if (!std::strcmp(argv[i], "--resolution") && i + 1 < argc) in.resolution = std::stod(argv[++i]);
    else in.benchmark_args.push_back(argv[i]);
  }
  if (!path.empty()) in.image = cv::imread(path, cv::IMREAD_COLOR);
  if (in.image.empty()) {
    std::cerr << "usage: " << tool << " --image IMAGE [--resolution M_PER_PX] [benchmark flags]"
              << (path.empty() ? "" : " (cannot read " + path + ")") << "\n";
    return false;
  }
  cv::setNumThreads(1);
  mallopt(M_MMAP_THRESHOLD, 512 << 20);
  mallopt(M_TRIM_THRESHOLD, 1024 << 20);
  std::ifstream load("/proc/loadavg");
  std::string loadavg;
  std::getline(load, loadavg);
  std::cout << tool << ": image " << in.image.cols << " x " << in.image.rows << " at "
            << in.resolution << " m/px; OpenCV threads 1; load average " << loadavg << "\n";
  return true;
}

}  // namespace canopy_mcl::bench
