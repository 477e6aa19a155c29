// Canopy extraction (paper Algorithm 1): what the map and the scans rely on.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

#include "canopy_mcl/canopy_extractor.h"

using namespace canopy_mcl;

namespace {

const cv::Scalar kSoilBgr(70, 95, 135);    // hue ~11 (OpenCV): outside the paper's band
const cv::Scalar kLeafBgr(40, 120, 70);    // hue ~50: inside it

cv::Mat soil(int w = 400, int h = 300) { return cv::Mat(h, w, CV_8UC3, kSoilBgr); }

CanopyExtractorParams paper(double min_area_m2 = kPaperMinAreaM2) {
  CanopyExtractorParams p;
  p.mode = ExtractionMode::kPaper;
  p.min_canopy_area_m2 = min_area_m2;
  return p;
}

}  // namespace

TEST(CanopyExtractor, KeepsCanopiesAboveTheAreaThresholdAndDropsWeeds) {
  cv::Mat img = soil();
  cv::circle(img, {100, 150}, 60, kLeafBgr, cv::FILLED);  // 0.9 m radius at 0.015 m/px
  cv::circle(img, {300, 150}, 50, kLeafBgr, cv::FILLED);
  cv::circle(img, {200, 40}, 5, kLeafBgr, cv::FILLED);    // a weed
  const CanopyExtraction r = extractCanopies(img, 0.015, paper(0.5));
  ASSERT_EQ(r.canopies.size(), 2u);
  EXPECT_EQ(r.mask.at<uint8_t>(40, 200), 0) << "the weed must be filtered out";
  EXPECT_EQ(r.mask.at<uint8_t>(150, 100), 255);
  EXPECT_EQ(r.mask.at<uint8_t>(150, 300), 255);
  EXPECT_EQ(r.mask.at<uint8_t>(150, 200), 0);
  for (const DetectedCanopy& c : r.canopies) {
    const bool left = c.centroid_px.x < 200;
    const double radius_px = left ? 60 : 50;
    EXPECT_NEAR(c.centroid_px.x, left ? 100 : 300, 0.5);
    EXPECT_NEAR(c.centroid_px.y, 150, 0.5);
    const double expected_m2 = M_PI * radius_px * radius_px * 0.015 * 0.015;
    EXPECT_NEAR(c.area_m2, expected_m2, 0.03 * expected_m2);
  }
}

TEST(CanopyExtractor, FillsHolesInsideACanopy) {
  cv::Mat img = soil();
  cv::circle(img, {200, 150}, 80, kLeafBgr, cv::FILLED);
  cv::circle(img, {200, 150}, 15, kSoilBgr, cv::FILLED);  // a gap in the foliage
  const CanopyExtraction r = extractCanopies(img, 0.02, paper(1.0));
  ASSERT_EQ(r.canopies.size(), 1u);
  EXPECT_EQ(r.mask.at<uint8_t>(150, 200), 255);
}

TEST(CanopyExtractor, AreaThresholdIsInSquareMetresSoItHoldsAtEveryAltitude) {
  // The same 6 m^2 canopy seen at two scales is kept at both; a 4 m^2 one at neither.
  for (double res : {0.026, 0.0157}) {
    cv::Mat img = soil(800, 600);
    const double big_px = std::sqrt(6.0 / M_PI) / res, small_px = std::sqrt(4.0 / M_PI) / res;
    cv::circle(img, {200, 300}, static_cast<int>(std::lround(big_px)), kLeafBgr, cv::FILLED);
    cv::circle(img, {600, 300}, static_cast<int>(std::lround(small_px)), kLeafBgr, cv::FILLED);
    const CanopyExtraction r = extractCanopies(img, res, paper());  // 5.41 m^2
    ASSERT_EQ(r.canopies.size(), 1u) << "at " << res << " m/px";
    EXPECT_LT(r.canopies[0].centroid_px.x, 400);
  }
}

TEST(CanopyExtractor, PaperDefaultsMatchTheReference) {
  const CanopyExtractorParams p = paper();
  EXPECT_EQ(p.band.lower, cv::Scalar(25, 13, 0));
  EXPECT_EQ(p.band.upper, cv::Scalar(105, 255, 255));
  EXPECT_NEAR(p.min_canopy_area_m2, 8000 * 0.026 * 0.026, 1e-9);
}

TEST(CanopyExtractor, RejectsBadInputWithAClearError) {
  EXPECT_THROW(extractCanopies(cv::Mat(), 0.026), std::invalid_argument);
  EXPECT_THROW(extractCanopies(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), 0.026),
               std::invalid_argument);
  EXPECT_THROW(extractCanopies(soil(), 0.0), std::invalid_argument);
  EXPECT_THROW(extractCanopies(soil(), -1.0), std::invalid_argument);
  EXPECT_THROW(extractCanopies(soil(), std::nan("")), std::invalid_argument);
  CanopyExtractorParams nan_area;
  nan_area.min_canopy_area_m2 = std::nan("");
  EXPECT_THROW(extractCanopies(soil(), 0.026, nan_area), std::invalid_argument);
  CanopyExtractorParams nan_band;
  nan_band.band.upper[0] = std::nan("");
  EXPECT_THROW(extractCanopies(soil(), 0.026, nan_band), std::invalid_argument);
  EXPECT_THROW(parseExtractionMode("otsu"), std::invalid_argument);
}

TEST(CanopyExtractor, AnImageWithoutCanopiesGivesAnEmptyResult) {
  for (ExtractionMode mode : {ExtractionMode::kPaper, ExtractionMode::kAuto}) {
    CanopyExtractorParams p;
    p.mode = mode;
    const CanopyExtraction r = extractCanopies(soil(), 0.026, p);
    EXPECT_TRUE(r.canopies.empty()) << toString(mode);
    EXPECT_EQ(cv::countNonZero(r.mask), 0);
  }
}

// Auto mode on green ground: the band joins grass and trees, the vegetation index does not.
TEST(CanopyExtractor, AutoModeSeparatesDarkCanopiesFromGreenGrass) {
  const cv::Scalar grass(60, 150, 110);   // bright, green (inside the paper's band)
  const cv::Scalar crown(30, 80, 45);     // dark green
  cv::Mat img(300, 400, CV_8UC3, grass);
  cv::circle(img, {100, 150}, 50, crown, cv::FILLED);
  cv::circle(img, {280, 150}, 60, crown, cv::FILLED);
  cv::rectangle(img, {0, 0}, {399, 20}, cv::Scalar(255, 255, 255), cv::FILLED);  // no-data
  const CanopyExtraction paper_result = extractCanopies(img, 0.05, paper());
  ASSERT_EQ(paper_result.canopies.size(), 1u) << "the fixed band sees one big region";
  const CanopyExtraction r = extractCanopies(img, 0.05);  // auto
  ASSERT_EQ(r.canopies.size(), 2u);
  EXPECT_EQ(r.mask.at<uint8_t>(150, 100), 255);
  EXPECT_EQ(r.mask.at<uint8_t>(150, 190), 0);
  EXPECT_EQ(r.mask.at<uint8_t>(10, 200), 0) << "no-data white is not canopy";
  EXPECT_NEAR(r.valid_area_m2, 400 * 279 * 0.05 * 0.05, 1.0) << "the white band is no-data";
}

// A grass strip or a patch of pale weeds passes the vegetation index but is evenly lit; a
// crown seen from above shows shaded leaves and gaps as dark as the crowns' typical pixel.
TEST(CanopyExtractor, AutoModeCountsOnlyTreesWithAShadeOfTheirOwn) {
  cv::Mat img(300, 400, CV_8UC3, cv::Scalar(150, 165, 180));  // bare, bright soil
  cv::RNG rng(7);
  for (const cv::Point c : {cv::Point(70, 80), cv::Point(200, 80), cv::Point(330, 80)}) {
    cv::circle(img, c, 25, cv::Scalar(40, 70, 45), cv::FILLED);
    for (int k = 0; k < 40; ++k)  // shaded leaves and gaps
      cv::circle(img, c + cv::Point(rng.uniform(-18, 19), rng.uniform(-18, 19)), 2, cv::Scalar(20, 35, 22), cv::FILLED);
  }
  cv::ellipse(img, {200, 220}, {15, 40}, 0, 0, 360, cv::Scalar(100, 130, 100), cv::FILLED);  // pale grass
  const CanopyExtraction r = extractCanopies(img, 0.1);
  EXPECT_EQ(r.canopies.size(), 3u);
  EXPECT_EQ(r.trees.at<uint8_t>(220, 200), 0) << "evenly lit grass is not a tree";
  EXPECT_EQ(r.mask.at<uint8_t>(220, 200), 0) << "... nor canopy";
  EXPECT_EQ(r.trees.at<uint8_t>(80, 200), 255);
  CanopyExtractorParams off;
  off.shade_fraction = 0;  // the rule off: the grass counts
  EXPECT_EQ(extractCanopies(img, 0.1, off).canopies.size(), 4u);
}

// A young tree planted among old ones is a tree, however small beside them; the canopy area holds
// it from canopy_area_fraction of the median crown.
TEST(CanopyExtractor, AutoModeFindsAYoungTreeBesideOldOnes) {
  cv::Mat img(300, 500, CV_8UC3, cv::Scalar(150, 165, 180));  // bare, bright soil
  cv::RNG rng(7);
  auto crown = [&](cv::Point c, int radius) {
    cv::circle(img, c, radius, cv::Scalar(40, 70, 45), cv::FILLED);
    for (int k = 0; k < radius * radius / 15; ++k)  // shaded leaves and gaps
      cv::circle(img, c + cv::Point(rng.uniform(-radius + 3, radius - 2), rng.uniform(-radius + 3, radius - 2)), 2,
                 cv::Scalar(20, 35, 22), cv::FILLED);
  };
  for (const cv::Point c : {cv::Point(70, 80), cv::Point(200, 80), cv::Point(330, 80), cv::Point(70, 220),
                            cv::Point(330, 220)})
    crown(c, 25);                      // 2.5 m crowns at 0.1 m/px
  const cv::Point young(200, 80 + 25 + 12 + 6);
  crown(young, 6);                     // 0.6 m, 1.2 m from an old crown's edge
  const CanopyExtraction r = extractCanopies(img, 0.1);
  EXPECT_EQ(r.canopies.size(), 6u);
  EXPECT_EQ(r.trees.at<uint8_t>(young), 255) << "the young tree is counted";
  EXPECT_EQ(r.mask.at<uint8_t>(young), 0) << "a twentieth of the median crown: not in the canopy area";
  CanopyExtractorParams all;
  all.canopy_area_fraction = 0.03;
  EXPECT_EQ(extractCanopies(img, 0.1, all).mask.at<uint8_t>(young), 255) << "... unless asked";
}

TEST(CanopyExtractor, AutoModeDropsWeedsAndFindsTheCrownSize) {
  cv::Mat img = soil();
  cv::circle(img, {100, 150}, 60, kLeafBgr, cv::FILLED);
  cv::circle(img, {300, 150}, 50, kLeafBgr, cv::FILLED);
  cv::circle(img, {200, 40}, 4, kLeafBgr, cv::FILLED);  // a weed: far below the median area
  const CanopyExtraction r = extractCanopies(img, 0.015);
  EXPECT_EQ(r.canopies.size(), 2u);
  EXPECT_GT(r.min_area_used_m2, 0.0);
  // The 90th percentile of the crowns' half-widths: between the two radii (0.75, 0.9 m).
  EXPECT_GT(r.crown_radius_m, 0.7);
  EXPECT_LT(r.crown_radius_m, 0.95);
}

// Dense groves: crowns that touch along a row are one region of vegetation but several trees.
TEST(CanopyExtractor, AutoModeSplitsTouchingCrownsIntoTrees) {
  const double res = 0.1;                       // 3 m crowns 5 m apart: they overlap by 1 m
  cv::Mat img = soil(700, 300);
  for (int k = 0; k < 5; ++k) cv::circle(img, {100 + 50 * k, 120}, 30, kLeafBgr, cv::FILLED);
  cv::circle(img, {200, 230}, 30, kLeafBgr, cv::FILLED);  // a lone tree
  const CanopyExtraction r = extractCanopies(img, res);
  ASSERT_EQ(r.canopies.size(), 6u);
  for (const DetectedCanopy& c : r.canopies) {
    const bool lone = c.centroid_px.y > 180;
    const double x = lone ? 200 : 100 + 50 * std::round((c.centroid_px.x - 100) / 50);
    EXPECT_NEAR(c.centroid_px.x, x, 3.0);
    EXPECT_NEAR(c.centroid_px.y, lone ? 230 : 120, 3.0);
  }
  // The canopy area stays whole; the trees mask has one component per tree.
  cv::Mat labels;
  EXPECT_EQ(cv::connectedComponents(r.mask, labels, 8), 1 + 2);
  EXPECT_EQ(cv::connectedComponents(r.trees, labels, 8), 1 + 6);
  EXPECT_EQ(r.mask.at<uint8_t>(120, 125), 255) << "between two touching crowns: canopy";
  EXPECT_LT(cv::countNonZero(r.trees(cv::Rect(118, 120, 15, 1))), 15) << "... but cut between two trees";
}

// Where a tree stands (position_px, the trunk reference's trunks) is its whole crown's centroid;
// the counted crown stops one crown radius from its seed, so a lobe beyond that moves only the
// position.
TEST(CanopyExtractor, AutoModePlacesATreeAtItsWholeCrownsCentroid) {
  const double res = 0.1;
  cv::Mat img = soil(700, 300), lobed = cv::Mat::zeros(img.size(), CV_8UC1);
  for (int k = 0; k < 5; ++k) cv::circle(img, {80 + 120 * k, 80}, 25, kLeafBgr, cv::FILLED);
  cv::circle(lobed, {300, 210}, 25, cv::Scalar(255), cv::FILLED);
  cv::rectangle(lobed, {315, 198}, {334, 222}, cv::Scalar(255), cv::FILLED);  // a lobe east, out to 1.35 radii
  img.setTo(kLeafBgr, lobed);
  const cv::Moments whole = cv::moments(lobed, true);
  const cv::Point2d centre(whole.m10 / whole.m00, whole.m01 / whole.m00);
  const CanopyExtraction r = extractCanopies(img, res);
  ASSERT_EQ(r.canopies.size(), 6u);
  for (const DetectedCanopy& c : r.canopies) {
    if (c.centroid_px.y < 150) {  // round crowns: both at the centre
      EXPECT_NEAR(c.position_px.x, c.centroid_px.x, 1.0);
      EXPECT_NEAR(c.position_px.y, c.centroid_px.y, 1.0);
      continue;
    }
    EXPECT_NEAR(c.position_px.x, centre.x, 0.5);
    EXPECT_NEAR(c.position_px.y, centre.y, 0.5);
    EXPECT_LT(c.centroid_px.x, centre.x - 1.0) << "the counted crown leaves the lobe's tip out";
  }
}

TEST(CanopyExtractor, AutoModeIsTheSameAtAnyResolution) {
  // One orchard at 0.02 and 0.1 m/px: the same trees (the fine one is segmented at about
  // working_resolution_m and outlined at its own).
  std::vector<size_t> counts;
  for (double res : {0.02, 0.1}) {
    const double px = 1.0 / res;  // pixels per metre
    cv::Mat img = soil(static_cast<int>(40 * px), static_cast<int>(20 * px));
    for (int row = 0; row < 2; ++row)
      for (int k = 0; k < 6; ++k)
        cv::circle(img, cv::Point(static_cast<int>((5 + 6 * k) * px), static_cast<int>((5 + 9 * row) * px)),
                   static_cast<int>(2.0 * px), kLeafBgr, cv::FILLED);
    const CanopyExtraction r = extractCanopies(img, res);
    counts.push_back(r.canopies.size());
    for (const DetectedCanopy& c : r.canopies) EXPECT_NEAR(c.area_m2, M_PI * 4.0, 0.15 * M_PI * 4.0) << res;
  }
  EXPECT_EQ(counts[0], 12u);
  EXPECT_EQ(counts[1], 12u);
}

TEST(CanopyExtractor, AKnownValidAreaIsRespected) {
  cv::Mat img = soil();
  cv::circle(img, {100, 150}, 60, kLeafBgr, cv::FILLED);
  cv::circle(img, {300, 150}, 60, kLeafBgr, cv::FILLED);
  cv::Mat valid(img.size(), CV_8UC1, cv::Scalar(255));
  valid(cv::Rect(200, 0, 200, 300)).setTo(0);  // e.g. transparent in the alpha band
  for (ExtractionMode mode : {ExtractionMode::kAuto, ExtractionMode::kPaper}) {
    CanopyExtractorParams p = paper(0.5);
    p.mode = mode;
    const CanopyExtraction r = extractCanopies(img, 0.015, p, valid);
    ASSERT_EQ(r.canopies.size(), 1u) << toString(mode);
    EXPECT_LT(r.canopies[0].centroid_px.x, 200);
    EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(200, 0, 200, 300))), 0);
    EXPECT_NEAR(r.valid_area_m2, 200 * 300 * 0.015 * 0.015, 0.05 * 200 * 300 * 0.015 * 0.015)
        << "measured at the working resolution";
  }
  EXPECT_THROW(extractCanopies(img, 0.015, {}, cv::Mat(10, 10, CV_8UC1, cv::Scalar(255))),
               std::invalid_argument);
}

// A parcel's edge cuts through crowns: one whose centre (its trunk) is inside shows at least
// half of itself and is a tree of the parcel; a smaller piece is the next parcel's tree, not
// counted, but still canopy that the robot sees (in the mask, which the map is built from).
TEST(CanopyExtractor, AutoModeCountsACrownCutByTheParcelsEdgeWhenHalfOfItIsInside) {
  cv::Mat img = soil(600, 300);
  for (int row : {80, 220})
    for (int x : {100, 220, 340}) cv::circle(img, {x, row}, 40, kLeafBgr, cv::FILLED);
  cv::circle(img, {515, 80}, 40, kLeafBgr, cv::FILLED);   // 65 of its 80 px inside the edge
  cv::circle(img, {555, 220}, 40, kLeafBgr, cv::FILLED);  // 25 px inside: about a quarter
  cv::Mat valid(img.size(), CV_8UC1, cv::Scalar(255));
  valid(cv::Rect(540, 0, 60, 300)).setTo(0);
  const CanopyExtraction r = extractCanopies(img, 0.05, {}, valid);
  ASSERT_EQ(r.canopies.size(), 7u);
  int cut = 0;
  for (const DetectedCanopy& c : r.canopies) {
    EXPECT_LT(c.centroid_px.x, 540);
    if (c.centroid_px.x > 440) {
      ++cut;
      EXPECT_NEAR(c.centroid_px.y, 80, 3.0) << "the quarter crown at row 220 is not counted";
    }
  }
  EXPECT_EQ(cut, 1);
  EXPECT_EQ(r.mask.at<uint8_t>(220, 530), 255) << "... but it is canopy";
  EXPECT_EQ(r.trees.at<uint8_t>(220, 530), 0);
  EXPECT_EQ(r.mask.at<uint8_t>(220, 560), 0) << "nothing outside the valid area";
}

TEST(CanopyExtractor, SeparatesTouchingCrownsOnRequest) {
  cv::Mat img = soil(500, 300);
  cv::circle(img, {150, 150}, 50, kLeafBgr, cv::FILLED);
  cv::circle(img, {235, 150}, 50, kLeafBgr, cv::FILLED);  // overlaps the first one
  cv::circle(img, {400, 150}, 50, kLeafBgr, cv::FILLED);  // alone: the typical crown
  CanopyExtractorParams p = paper(1.0);
  EXPECT_EQ(extractCanopies(img, 0.02, p).canopies.size(), 2u);
  p.separate_touching = true;
  const CanopyExtraction r = extractCanopies(img, 0.02, p);
  ASSERT_EQ(r.canopies.size(), 3u);
  for (const DetectedCanopy& c : r.canopies) EXPECT_NEAR(c.area_m2, M_PI * 50 * 50 * 0.0004, 0.25);
  EXPECT_EQ(r.mask.at<uint8_t>(150, 192), 0) << "cut across the neck";
}

// The live path extracts only the window its scan reaches, with the result in the frame's pixels.
TEST(CanopyExtractor, AroundTheScanOriginIsTheWindowsExtractionInFramePixels) {
  cv::Mat img = soil(900, 600);
  for (int k = 0; k < 5; ++k) cv::circle(img, {100 + 170 * k, 200}, 50, kLeafBgr, cv::FILLED);
  for (int k = 0; k < 5; ++k) cv::circle(img, {100 + 170 * k, 420}, 50, kLeafBgr, cv::FILLED);
  const cv::Point2d origin(440, 310);
  const double reach = 200;
  EXPECT_EQ(scanWindow(img.size(), origin, reach), cv::Rect(240, 110, 401, 401));
  // on the auto mode's block grid (0.13 m at 0.015 m/px: 9 px), from the frame's corner
  const cv::Rect w = scanWindow(img.size(), origin, reach, 9);
  EXPECT_EQ(w, cv::Rect(234, 108, 414, 405));
  const CanopyExtraction around = extractCanopiesAround(img, origin, reach, 0.015);
  const CanopyExtraction crop = extractCanopies(img(w).clone(), 0.015);
  ASSERT_EQ(around.mask.size(), img.size());
  EXPECT_EQ(cv::countNonZero(around.mask(cv::Rect(0, 0, 234, 600))), 0) << "nothing outside the window";
  EXPECT_EQ(cv::countNonZero(around.mask(w) != crop.mask), 0);
  ASSERT_EQ(around.canopies.size(), crop.canopies.size());
  for (size_t i = 0; i < crop.canopies.size(); ++i) {
    EXPECT_NEAR(around.canopies[i].centroid_px.x, crop.canopies[i].centroid_px.x + w.x, 1e-9);
    EXPECT_NEAR(around.canopies[i].centroid_px.y, crop.canopies[i].centroid_px.y + w.y, 1e-9);
  }
  // where the scan reaches (the window less its margin), the whole frame's canopies, up to their
  // edges' blocks: the crown size is the window's (here 0.68 m against the frame's 0.76 m)
  const CanopyExtraction whole = extractCanopies(img, 0.015);
  cv::Mat disc = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::circle(disc, origin, static_cast<int>(reach - kScanWindowMarginM / 0.015), 255, cv::FILLED);
  EXPECT_LT(cv::countNonZero((around.mask != whole.mask) & disc), 0.03 * cv::countNonZero(disc));
  // an origin outside the frame sees nothing
  EXPECT_EQ(cv::countNonZero(extractCanopiesAround(img, {-20, 10}, reach, 0.015).mask), 0);
  EXPECT_THROW(extractCanopiesAround(img, origin, 0.0, 0.015), std::invalid_argument);
}
