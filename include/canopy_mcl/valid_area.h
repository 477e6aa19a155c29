// The valid area of a top-view image: where it shows ground at all. Real orthophotos carry
// no-data outside the parcel (white or black fill, a transparent alpha band, a GeoTIFF nodata
// value); statistics are taken inside the valid area only, and outside it the map is unknown.
#pragma once

#include <opencv2/core.hpp>

#include <string>

namespace canopy_mcl {

// No-data fill found in the image itself: regions that touch the image border and cover at
// least 0.5 % of it (outside a parcel, the padding of a rotated raster), either white (all
// channels >= 250) or black (all <= 5), or of any other one flat colour that runs along the
// border for at least 1 % of its length (a GIS export's grey, or white that a colour
// correction of the whole image turned beige). Such a colour is flooded from its border runs
// (within 6 per channel) and kept only where the flood is of one colour, at least half its
// pixels within 1 of its modal colour (fill is; a smooth shadow or a gradient of soil that
// passes the flood's tolerance is not), and only where at least a fifth of the pixels
// elsewhere differ from their neighbour (imagery; a drawn background of one colour is
// ground). Dark shadows or bright roofs inside the image are not. Returns CV_8UC1,
// 255 = valid. bgr: CV_8UC3.
cv::Mat findValidArea(const cv::Mat& bgr);

// findValidArea, and also inside `known` when given (CV_8UC1, non-zero = valid: an alpha band or
// a nodata mask read with the image). Throws std::invalid_argument when `known` is not an 8-bit
// single-channel mask of the image's size.
cv::Mat validArea(const cv::Mat& bgr, const cv::Mat& known);

// The arguments of what takes a canopy mask: a non-empty CV_8UC1 mask, a valid-area mask empty
// or like it, a positive finite scale (m/px). Throws std::invalid_argument naming `who`.
void checkMaskArguments(const std::string& who, const cv::Mat& mask, const cv::Mat& valid, double metres_per_pixel);

}  // namespace canopy_mcl
