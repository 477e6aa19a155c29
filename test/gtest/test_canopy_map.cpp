// Canopy map: the paper's encoding, map_server's files and the OccupancyGrid order.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/errors.h"

using namespace canopy_mcl;

namespace {
cv::Mat twoCanopies() {
  cv::Mat m = cv::Mat::zeros(100, 160, CV_8UC1);
  cv::circle(m, {40, 30}, 20, 255, cv::FILLED);   // upper left
  cv::circle(m, {120, 60}, 25, 255, cv::FILLED);
  return m;
}
std::string tmpPrefix(const char* name) { return std::string("/tmp/canopy_mcl_test_") + name; }
}  // namespace

TEST(CanopyMap, OutlineIsOccupiedInteriorUnknownBackgroundFree) {
  const CanopyMap map = buildCanopyMap(twoCanopies(), 0.05);
  EXPECT_EQ(map.canopies, 2);
  EXPECT_EQ(map.image.at<uint8_t>(30, 40), kMapInterior);
  EXPECT_EQ(map.image.at<uint8_t>(30, 60), kMapOutline) << "right edge of the first disc";
  EXPECT_EQ(map.image.at<uint8_t>(30, 58), kMapOutline) << "3 px thick, inwards";
  EXPECT_EQ(map.image.at<uint8_t>(30, 55), kMapInterior);
  EXPECT_EQ(map.image.at<uint8_t>(30, 61), kMapFree) << "the ground beside the canopy stays free";
  EXPECT_EQ(map.image.at<uint8_t>(5, 150), kMapFree);
  // nothing but the three values
  cv::Mat other = (map.image != kMapFree) & (map.image != kMapInterior) & (map.image != kMapOutline);
  EXPECT_EQ(cv::countNonZero(other), 0);
}

TEST(CanopyMap, GroundEnclosedByCanopyHasItsBorderOutlined) {
  // Crowns merged into a ring around free ground (a dense grove's aisle network): a scan taken
  // in the ground ends on its border, which must be an outline for the likelihood field.
  cv::Mat m = cv::Mat::zeros(100, 160, CV_8UC1);
  cv::circle(m, {80, 50}, 40, 255, cv::FILLED);
  cv::circle(m, {80, 50}, 20, 0, cv::FILLED);  // the enclosed ground
  const CanopyMap map = buildCanopyMap(m, 0.05);
  EXPECT_EQ(map.canopies, 1);                       // one canopy region, with a hole
  EXPECT_EQ(map.image.at<uint8_t>(50, 80), kMapFree);  // the hole's middle
  EXPECT_EQ(map.image.at<uint8_t>(50, 101), kMapOutline) << "the hole's border, inside the ring";
  EXPECT_EQ(map.image.at<uint8_t>(50, 110), kMapInterior);
  EXPECT_EQ(map.image.at<uint8_t>(50, 120), kMapOutline) << "the ring's outer border";
}

TEST(CanopyMap, OccupancyDataStartsAtTheBottomRowAsMapServerDoes) {
  const CanopyMap map = buildCanopyMap(twoCanopies(), 0.05);
  const auto data = toOccupancyData(map);
  ASSERT_EQ(data.size(), 160u * 100u);
  // cell (col 40, image row 30) is at grid row 100 - 1 - 30 = 69 of a y-up grid
  EXPECT_EQ(data[69 * 160 + 40], -1);
  EXPECT_EQ(data[69 * 160 + 60], 100);
  EXPECT_EQ(data[0], 0);
}

TEST(CanopyMap, MapServerFilesRoundTrip) {
  CanopyMap map = buildCanopyMap(twoCanopies(), 0.026);
  const std::string prefix = tmpPrefix("roundtrip");
  writeMapServerFiles(map, prefix);
  const CanopyMap back = loadMapServerFiles(prefix + ".yaml");
  EXPECT_DOUBLE_EQ(back.resolution, 0.026);
  EXPECT_EQ(cv::countNonZero(back.image != map.image), 0);
  std::ifstream yaml(prefix + ".yaml");
  const std::string text((std::istreambuf_iterator<char>(yaml)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("negate: 1"), std::string::npos);
  EXPECT_NE(text.find("image: canopy_mcl_test_roundtrip.pgm"), std::string::npos);
  std::remove((prefix + ".yaml").c_str());
  std::remove((prefix + ".pgm").c_str());
}

TEST(CanopyMap, AMapThatCannotBeWrittenLeavesNoFileAndSaysWhy) {
  const CanopyMap map = buildCanopyMap(twoCanopies(), 0.026);
  try {
    writeMapServerFiles(map, "/proc/canopy_mcl_no_such_folder/map");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_STREQ(e.what(), "cannot write /proc/canopy_mcl_no_such_folder/map.pgm: No such file or directory");
  }
  // the YAML's folder refuses it: the image written aside is removed, nothing is renamed in
  const std::string prefix = tmpPrefix("half");
  ASSERT_EQ(::mkdir((prefix + ".yaml").c_str(), 0755), 0);  // a folder where the YAML goes
  EXPECT_THROW(writeMapServerFiles(map, prefix), FileError);
  std::ifstream pgm(prefix + ".pgm");
  EXPECT_FALSE(pgm.good());
  ::rmdir((prefix + ".yaml").c_str());
}

TEST(CanopyMap, LoadsAMapServerMapWithoutNegate) {
  // map_saver style: white free (254), black occupied (0), grey unknown (205)
  cv::Mat img(10, 10, CV_8UC1, cv::Scalar(254));
  img.at<uint8_t>(2, 2) = 0;
  img.at<uint8_t>(3, 3) = 205;
  const std::string prefix = tmpPrefix("saver");
  cv::imwrite(prefix + ".pgm", img);
  std::ofstream(prefix + ".yaml") << "image: " << prefix << ".pgm\nresolution: 0.1\n"
                                  << "origin: [1.0, 2.0, 0.0]\nnegate: 0\n"
                                  << "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const CanopyMap map = loadMapServerFiles(prefix + ".yaml");
  EXPECT_EQ(map.image.at<uint8_t>(2, 2), kMapOutline);
  EXPECT_EQ(map.image.at<uint8_t>(3, 3), kMapInterior);
  EXPECT_EQ(map.image.at<uint8_t>(0, 0), kMapFree);
  EXPECT_DOUBLE_EQ(map.origin_x, 1.0);
  std::remove((prefix + ".yaml").c_str());
  std::remove((prefix + ".pgm").c_str());
}

TEST(CanopyMap, AMapYamlsModeIsReadAsMapServerReadsIt) {
  const std::string prefix = tmpPrefix("modes");
  cv::Mat pgm(1, 3, CV_8UC1);
  pgm.at<uint8_t>(0, 0) = 0, pgm.at<uint8_t>(0, 1) = 100, pgm.at<uint8_t>(0, 2) = 254;
  ASSERT_TRUE(cv::imwrite(prefix + ".pgm", pgm));
  const std::string head = "image: " + prefix + ".pgm\nresolution: 0.1\norigin: [0, 0, 0]\n";
  auto cells = [&](const std::string& extra) {
    std::ofstream(prefix + ".yaml") << head << extra;
    const cv::Mat m = loadMapServerFiles(prefix + ".yaml").image;
    return std::vector<int>{m.at<uint8_t>(0, 0), m.at<uint8_t>(0, 1), m.at<uint8_t>(0, 2)};
  };
  // raw: the pixel is the cell (0 free, 100 occupied, others unknown); trinary and scale: by thresholds
  EXPECT_EQ(cells("mode: raw\n"), (std::vector<int>{kMapFree, kMapOutline, kMapInterior}));
  EXPECT_EQ(cells("mode: trinary\n"), (std::vector<int>{kMapOutline, kMapInterior, kMapFree}));
  EXPECT_EQ(cells("mode: scale\n"), cells(""));
  EXPECT_EQ(cells("mode: raw\nnegate: 1\n"), (std::vector<int>{kMapInterior, kMapInterior, kMapInterior}));
  for (const auto& [extra, message] : std::vector<std::pair<std::string, std::string>>{
           {"mode: Trinary\n", "mode 'Trinary' is not one of map_server's: trinary, scale, raw"},
           {"negate: yes\n", "negate is not a 0 or 1: 'yes'"},
           {"free_thresh: low\n", "free_thresh is not a number: 'low'"}}) {
    try {
      cells(extra);
      FAIL() << extra;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
  std::remove((prefix + ".yaml").c_str());
  std::remove((prefix + ".pgm").c_str());
}

TEST(CanopyMap, RejectsUselessMapsAndBadFiles) {
  EXPECT_THROW(buildCanopyMap(cv::Mat::zeros(50, 50, CV_8UC1), 0.05), std::invalid_argument);
  EXPECT_THROW(buildCanopyMap(cv::Mat(50, 50, CV_8UC1, cv::Scalar(255)), 0.05),
               std::invalid_argument);
  EXPECT_THROW(buildCanopyMap(twoCanopies(), 0.0), std::invalid_argument);
  EXPECT_THROW(buildCanopyMap(twoCanopies(), std::nan("")), std::invalid_argument);
  EXPECT_THROW(buildCanopyMap(cv::Mat(), 0.05), std::invalid_argument);
  // files that cannot be read are FileError (OSError in Python), bad contents invalid_argument
  EXPECT_THROW(loadMapServerFiles("/nonexistent/map.yaml"), FileError);
  const std::string prefix = tmpPrefix("bad");
  std::ofstream(prefix + ".yaml") << "image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n";
  EXPECT_THROW(loadMapServerFiles(prefix + ".yaml"), FileError);
  // a YAML the loader refuses, with a message that names the problem
  const auto expectRefused = [&](const std::string& yaml, const std::string& named, const char* why) {
    std::ofstream(prefix + ".yaml") << yaml;
    try {
      loadMapServerFiles(prefix + ".yaml");
      ADD_FAILURE() << why;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(named), std::string::npos) << e.what();
    }
  };
  expectRefused("image: missing.pgm\norigin: [0, 0, 0]\n", "resolution", "a YAML without resolution must be rejected");
  // swapped thresholds (map_server refuses them too): every unknown pixel would be occupied
  expectRefused("image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.1\nfree_thresh: 0.9\n",
                "free_thresh", "free_thresh above occupied_thresh must be rejected");
  // a NaN origin would put every particle at NaN
  expectRefused("image: missing.pgm\nresolution: 0.1\norigin: [.nan, 0, 0]\n", "origin must be three finite numbers",
                "a NaN origin must be rejected");
  expectRefused("image: [unclosed\n", "not YAML", "a file that is not YAML must be rejected");
  std::remove((prefix + ".yaml").c_str());
}
