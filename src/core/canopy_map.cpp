#include "canopy_mcl/canopy_map.h"

#include "canopy_mcl/errors.h"
#include "canopy_mcl/valid_area.h"
#include "canopy_mcl/whole_files.h"
#include "yaml_file.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace canopy_mcl {

CanopyMap buildCanopyMap(const cv::Mat& mask, double mpp, int outline_px, const cv::Mat& valid) {
  checkMaskArguments("buildCanopyMap", mask, valid, mpp);
  if (outline_px < 1) throw std::invalid_argument("buildCanopyMap: outline_px must be >= 1");
  const int canopy_px = cv::countNonZero(mask);
  if (canopy_px == 0)
    throw std::invalid_argument("buildCanopyMap: the mask holds no canopy: nothing to localize "
                                "against (check the extraction mode, resolution and thresholds)");
  if (canopy_px == static_cast<int>(mask.total()))
    throw std::invalid_argument("buildCanopyMap: the mask is canopy everywhere: no free space "
                                "for the robot (check the extraction mode and thresholds)");

  CanopyMap map;
  map.resolution = mpp;
  map.image = cv::Mat(mask.size(), CV_8UC1, cv::Scalar(kMapFree));
  map.image.setTo(kMapInterior, mask);
  // The outline: the canopy's pixels within outline_px of the ground (8-connected steps), its
  // edge pixels first. A scan ray stops at a canopy's first pixel, which is then the outline's
  // first pixel, as on a map of outlines where a ray stops at the first occupied cell (contours
  // drawn that thick would reach up to 2 px out into the ground). Every border between canopy
  // and ground is outlined, the holes' too: where crowns merge into a network (dense groves),
  // the ground they enclose is where the robot drives. The image's border is not an edge.
  const cv::Mat canopy = mask != 0;
  cv::Mat core;
  cv::erode(canopy, core, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}), {-1, -1}, outline_px,
            cv::BORDER_CONSTANT, cv::Scalar(255));
  map.image.setTo(kMapOutline, canopy & ~core);
  std::vector<std::vector<cv::Point>> outer;
  cv::Mat work = canopy.clone();
  cv::findContours(work, outer, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  map.canopies = static_cast<int>(outer.size());
  if (!valid.empty()) {
    // Outside the image's valid area nothing is known: not free (no particle, no path there).
    map.image.setTo(kMapInterior, (valid == 0) & (map.image == kMapFree));
    if (cv::countNonZero(map.image == kMapFree) == 0)
      throw std::invalid_argument("buildCanopyMap: no free space in the image's valid area: nowhere "
                                  "for the robot");
  }
  return map;
}

std::vector<int8_t> toOccupancyData(const CanopyMap& map) {
  std::vector<int8_t> data(map.image.total());
  size_t k = 0;
  for (int row = map.image.rows - 1; row >= 0; --row) {
    const uint8_t* p = map.image.ptr<uint8_t>(row);
    for (int col = 0; col < map.image.cols; ++col)
      data[k++] = p[col] == kMapOutline ? 100 : p[col] == kMapFree ? 0 : -1;
  }
  return data;
}

void writeMapServerFiles(const CanopyMap& map, const std::string& prefix) {
  const std::string pgm = prefix + ".pgm", yaml = prefix + ".yaml";
  std::vector<uchar> image;
  if (!cv::imencode(".pgm", map.image, image)) throw FileError("cannot encode the map image for " + pgm);
  const auto slash = pgm.find_last_of('/');
  const std::string image_name = slash == std::string::npos ? pgm : pgm.substr(slash + 1);
  std::ostringstream out;
  out.precision(10);
  out << "image: " << image_name << "\n"
      << "resolution: " << map.resolution << "\n"
      << "origin: [" << map.origin_x << ", " << map.origin_y << ", " << map.origin_yaw << "]\n"
      << "negate: 1\noccupied_thresh: 0.9\nfree_thresh: 0.1\n";
  const Georeference& g = map.georeference;
  if (g.valid()) {
    out.precision(12);
    out << "georeference:  # canopy_mcl: the map frame in a UTM zone (utm -> map)\n"
        << "  crs: \"" << g.crs << "\"\n  easting: " << g.easting << "\n  northing: " << g.northing
        << "\n  yaw: " << g.yaw << "\n";
  }
  // the YAML last: map_server reads it first, and it names the image
  writeWholeFiles({{pgm, std::string(image.begin(), image.end())}, {yaml, out.str()}});
}

namespace {

// As map_server reads the pixels, then as amcl takes its cells (0 free, 100 occupied, any other
// value unknown): trinary and scale alike (scale's values between are neither), raw the pixel
// itself as the cell's value.
cv::Mat cellsOfPixels(const cv::Mat& raw, bool raw_mode, bool negate, double occ, double free) {
  cv::Mat cells(raw.size(), CV_8UC1);
  for (int r = 0; r < raw.rows; ++r) {
    const uint8_t* in = raw.ptr<uint8_t>(r);
    uint8_t* o = cells.ptr<uint8_t>(r);
    for (int c = 0; c < raw.cols; ++c) {
      const int value = negate ? 255 - in[c] : in[c];
      if (raw_mode) {
        o[c] = value == 100 ? kMapOutline : value == 0 ? kMapFree : kMapInterior;
        continue;
      }
      const double p = (255 - value) / 255.0;  // the occupancy probability map_server computes
      o[c] = p > occ ? kMapOutline : p < free ? kMapFree : kMapInterior;
    }
  }
  return cells;
}

}  // namespace

CanopyMap loadMapServerFiles(const std::string& yaml_path) {
  const YAML::Node doc = loadYamlFile(yaml_path, "map YAML");
  auto need = [&](const char* key) {
    if (!doc[key]) throw std::invalid_argument(yaml_path + ": missing key '" + key + "'");
    return doc[key];
  };
  CanopyMap map;
  std::string image;
  try {
    image = need("image").as<std::string>();
    map.resolution = need("resolution").as<double>();
    const auto origin = need("origin").as<std::vector<double>>();
    if (origin.size() != 3) throw std::invalid_argument(yaml_path + ": origin must be [x, y, yaw]");
    map.origin_x = origin[0], map.origin_y = origin[1], map.origin_yaw = origin[2];
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(yaml_path + ": " + e.what());
  }
  if (!(map.resolution > 0) || !std::isfinite(map.resolution))
    throw std::invalid_argument(yaml_path + ": resolution must be positive");
  if (!std::isfinite(map.origin_x) || !std::isfinite(map.origin_y) || !std::isfinite(map.origin_yaw))
    throw std::invalid_argument(yaml_path + ": origin must be three finite numbers [x, y, yaw]");
  // map_server's keys, each named when it cannot be read
  auto read = [&](const char* key, auto fallback) {
    try {
      return doc[key] ? doc[key].as<decltype(fallback)>() : fallback;
    } catch (const YAML::Exception&) {
      throw std::invalid_argument(yaml_path + ": " + key + " is not a " +
                                  (std::is_same_v<decltype(fallback), double> ? "number" : "0 or 1") + ": '" +
                                  doc[key].as<std::string>("") + "'");
    }
  };
  const bool negate = read("negate", 0) != 0;
  const double occ = read("occupied_thresh", 0.65);
  const double free = read("free_thresh", 0.196);
  const std::string mode = doc["mode"] ? doc["mode"].as<std::string>("") : "trinary";
  if (mode != "trinary" && mode != "scale" && mode != "raw")
    throw std::invalid_argument(yaml_path + ": mode '" + mode + "' is not one of map_server's: trinary, scale, raw");
  // map_server's own check: swapped thresholds would make every unknown pixel occupied
  if (!(free >= 0 && free < occ && occ <= 1))
    throw std::invalid_argument(yaml_path + ": free_thresh (" + std::to_string(free) +
                                ") and occupied_thresh (" + std::to_string(occ) +
                                ") must satisfy 0 <= free_thresh < occupied_thresh <= 1");
  if (image.empty() || image[0] != '/') {
    const auto slash = yaml_path.find_last_of('/');
    if (slash != std::string::npos) image = yaml_path.substr(0, slash + 1) + image;
  }
  if (const YAML::Node g = doc["georeference"]) {
    try {
      map.georeference = {g["crs"].as<std::string>(), g["easting"].as<double>(), g["northing"].as<double>(),
                          g["yaw"] ? g["yaw"].as<double>() : 0.0};
    } catch (const YAML::Exception& e) {
      throw std::invalid_argument(yaml_path + ": georeference needs crs, easting, northing (and yaw): " + e.what());
    }
    const Georeference& r = map.georeference;
    if (r.crs.empty() || !std::isfinite(r.easting) || !std::isfinite(r.northing) || !std::isfinite(r.yaw))
      throw std::invalid_argument(yaml_path + ": georeference: crs must be named and easting, northing, yaw finite");
  }
  const cv::Mat raw = cv::imread(image, cv::IMREAD_GRAYSCALE);
  if (raw.empty()) throw FileError(yaml_path + ": cannot read map image " + image);
  map.image = cellsOfPixels(raw, mode == "raw", negate, occ, free);
  return map;
}

}  // namespace canopy_mcl
