// Canopy map: a canopy mask as an occupancy grid with the paper's encoding, in map_server's
// formats (PGM + YAML) and as an nav_msgs/OccupancyGrid-compatible array.
//
// Encoding (reference section 1): background 0 (free), canopy interior 128 (unknown, also
// outside the image's valid area), canopy outline 255: a canopy's edge pixels and 2 more inwards
// (3 px thick, occupied; the border of every canopy region and of every hole in one: a scan ray
// stops at its first pixel); saved with negate: 1, occupied_thresh 0.9,
// free_thresh 0.1. The likelihood field is built from the outlines; particles live on free cells.
// The map frame is y-up with its origin at the image's bottom-left corner, as map_server loads it.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace canopy_mcl {

inline constexpr uint8_t kMapFree = 0;
inline constexpr uint8_t kMapInterior = 128;
inline constexpr uint8_t kMapOutline = 255;

// Where the map frame lies on the Earth (REP 105's utm -> map): its origin's easting and
// northing in a UTM zone's CRS and its x axis from grid east, counter-clockwise. From a GeoTIFF
// (canopy_mcl.perception.georeference); kept in the map YAML as a `georeference` block, which
// map_server ignores.
struct Georeference {
  std::string crs;           // "EPSG:32633"; empty: the map is not georeferenced
  double easting = 0.0, northing = 0.0, yaw = 0.0;
  bool valid() const { return !crs.empty(); }
};

struct CanopyMap {
  cv::Mat image;             // CV_8UC1 in the encoding above, row 0 at the top (north)
  double resolution = 0.0;   // metres per pixel
  double origin_x = 0.0, origin_y = 0.0, origin_yaw = 0.0;  // map_server's origin
  Georeference georeference;

  int width() const { return image.cols; }
  int height() const { return image.rows; }
  int canopies = 0;          // outer canopy contours in the map (0 when loaded from a file)
};

// Builds a map from a canopy mask (CV_8UC1, non-zero = canopy). `valid` (optional, CV_8UC1 like
// the mask, non-zero = valid): outside the image's valid area the map is unknown (interior
// value), not free. Throws std::invalid_argument on an empty mask, a non-positive scale, a mask
// without any canopy (nothing to localize against) or one without free space (nowhere for the
// robot).
CanopyMap buildCanopyMap(const cv::Mat& mask, double metres_per_pixel, int outline_px = 3,
                         const cv::Mat& valid = cv::Mat());

// nav_msgs/OccupancyGrid data: row-major from the bottom row (map_server's order), values
// 100 occupied (outline), -1 unknown (interior), 0 free.
std::vector<int8_t> toOccupancyData(const CanopyMap& map);

// Writes PREFIX.pgm and PREFIX.yaml (image path relative to the YAML). Throws FileError
// (errors.h) when a file cannot be written.
void writeMapServerFiles(const CanopyMap& map, const std::string& prefix);

// Loads a map_server YAML + image written by us or by map_server's map_saver (trinary mode;
// negate, occupied_thresh and free_thresh honoured). Throws FileError for a file that cannot be
// read, std::invalid_argument for bad contents; both name the file and the problem.
CanopyMap loadMapServerFiles(const std::string& yaml_path);

}  // namespace canopy_mcl
