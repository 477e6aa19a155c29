// The LocalizationNodelet's count of lost scans: gaps in one publisher's numbering, not two
// publishers' interleaving.
#include <gtest/gtest.h>

#include "scan_loss.h"

namespace canopy_mcl {
namespace {

TEST(ScanLossCounter, AGapInOnePublishersNumberingIsLoss) {
  ScanLossCounter counter;
  EXPECT_EQ(counter.lostBefore("/virtual_scan", 7), 0u);
  EXPECT_EQ(counter.lostBefore("/virtual_scan", 8), 0u);
  EXPECT_EQ(counter.lostBefore("/virtual_scan", 12), 3u);
}

TEST(ScanLossCounter, TwoPublishersInterleavingLoseNothing) {
  ScanLossCounter counter;
  uint32_t lost = 0;
  for (uint32_t k = 1; k <= 50; ++k) {
    lost += counter.lostBefore("/virtual_scan", k);
    lost += counter.lostBefore("/lidar", 1000 + k);
  }
  EXPECT_EQ(lost, 0u);
}

TEST(ScanLossCounter, UnnumberedScansAndARestartAreNoLoss) {
  ScanLossCounter counter;
  for (int k = 0; k < 5; ++k) EXPECT_EQ(counter.lostBefore("/roscpp_node", 0), 0u);
  EXPECT_EQ(counter.lostBefore("/player", 900), 0u);
  counter.restart();  // a bag looped: numbering from 1 again
  EXPECT_EQ(counter.lostBefore("/player", 1), 0u);
  EXPECT_EQ(counter.lostBefore("/player", 2), 0u);
}

TEST(ScanLossCounter, PublishersThatComeAndGoDoNotGrowTheTable) {
  ScanLossCounter counter;
  for (uint32_t k = 1; k <= 10000; ++k) EXPECT_EQ(counter.lostBefore("/once_" + std::to_string(k), k), 0u);
}

}  // namespace
}  // namespace canopy_mcl
