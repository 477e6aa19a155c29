#include "canopy_mcl/valid_area.h"

#include <opencv2/imgproc.hpp>

#include <stdexcept>
#include <vector>

namespace canopy_mcl {

namespace {

bool extreme(const cv::Vec3b& c) {
  return (c[0] >= 250 && c[1] >= 250 && c[2] >= 250) || (c[0] <= 5 && c[1] <= 5 && c[2] <= 5);
}

// No-data fill touches the border: an image whose border has none has none (the usual case,
// and a scan of the border instead of the whole image).
bool borderHasExtremes(const cv::Mat& bgr) {
  for (int x = 0; x < bgr.cols; ++x)
    if (extreme(bgr.at<cv::Vec3b>(0, x)) || extreme(bgr.at<cv::Vec3b>(bgr.rows - 1, x))) return true;
  for (int y = 0; y < bgr.rows; ++y)
    if (extreme(bgr.at<cv::Vec3b>(y, 0)) || extreme(bgr.at<cv::Vec3b>(y, bgr.cols - 1))) return true;
  return false;
}

}  // namespace

cv::Mat findValidArea(const cv::Mat& bgr) {
  if (bgr.empty() || !borderHasExtremes(bgr)) return cv::Mat(bgr.size(), CV_8UC1, cv::Scalar(255));
  cv::Mat white, black;
  cv::inRange(bgr, cv::Scalar(250, 250, 250), cv::Scalar(255, 255, 255), white);
  cv::inRange(bgr, cv::Scalar(0, 0, 0), cv::Scalar(5, 5, 5), black);
  cv::Mat extreme = white | black, labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(extreme, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> valid(n, 255);
  const double min_area = 0.005 * static_cast<double>(bgr.total());
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool touches = x == 0 || y == 0 || x + w == bgr.cols || y + h == bgr.rows;
    if (touches && stats.at<int>(i, cv::CC_STAT_AREA) >= min_area) valid[i] = 0;
  }
  cv::Mat out(bgr.size(), CV_8UC1);
  for (int y = 0; y < out.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < out.cols; ++x) o[x] = valid[l[x]];
  }
  return out;
}

cv::Mat validArea(const cv::Mat& bgr, const cv::Mat& known) {
  cv::Mat valid = findValidArea(bgr);
  if (known.empty()) return valid;
  if (known.type() != CV_8UC1 || known.size() != bgr.size())
    throw std::invalid_argument("valid-area mask must be 8-bit, single-channel and " +
                                std::to_string(bgr.cols) + " x " + std::to_string(bgr.rows) +
                                " like the image, got " + std::to_string(known.cols) + " x " +
                                std::to_string(known.rows) + " of OpenCV type " + std::to_string(known.type()));
  valid.setTo(0, known == 0);
  return valid;
}

}  // namespace canopy_mcl
