// Scans lost on the way to the filter, counted from the gaps in each publisher's header.seq.
// Publishers that number their messages (rospy, rosbag play of them) leave gaps where scans were
// lost, usually to a full subscriber queue when the stream outruns the filter. Each publisher
// numbers its own: two on one topic interleave, which is no loss.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

namespace canopy_mcl {

class ScanLossCounter {
 public:
  // The scans lost just before this one (0 for the first of a publisher, or one that does not
  // number its messages).
  uint32_t lostBefore(const std::string& publisher, uint32_t seq) {
    if (last_.size() >= kMaxPublishers && !last_.count(publisher)) last_.clear();
    uint32_t& last = last_[publisher];
    const uint32_t lost = (last != 0 && seq > last + 1) ? seq - last - 1 : 0;
    last = seq;
    return lost;
  }
  // A replay numbers its messages afresh.
  void restart() { last_.clear(); }

 private:
  static constexpr size_t kMaxPublishers = 64;  // bounds the table against publishers that come and go
  std::map<std::string, uint32_t> last_;
};

}  // namespace canopy_mcl
