// Seeded watershed (Meyer's flooding): regions grow from labelled seeds over a relief, lowest
// pixels first, inside an allowed area. Used to split touching crowns: the relief is low at crown
// centres and rises towards the gaps between them.
#pragma once

#include <opencv2/core.hpp>

namespace canopy_mcl {

// relief: CV_32FC1; seeds: CV_32SC1, > 0 = the seed's label, 0 = to be flooded; allowed: CV_8UC1,
// non-zero where regions may grow (seeds outside it are ignored). Returns CV_32SC1 labels: each
// allowed pixel reachable from a seed (8-connected, through allowed pixels) gets the label of the
// seed whose flood reached it first, the others 0. Every region is therefore connected and holds
// its seed. The relief is quantised into 1024 levels between its minimum and maximum over the
// allowed pixels (a bucket queue: linear time). Throws std::invalid_argument on mismatched sizes
// or types.
// With max_distance > 0 a region also stops that far (pixels) from its seed's centroid.
cv::Mat seededWatershed(const cv::Mat& relief, const cv::Mat& seeds, const cv::Mat& allowed,
                        double max_distance = 0);

// Separates regions of a label image (CV_32SC1, 0 = background) so that no two pixels of
// different labels are 8-neighbours: of each such pair the earlier pixel in row-major order is set
// to 0. The cuts are one pixel wide.
void cutBetweenLabels(cv::Mat& labels);

}  // namespace canopy_mcl
