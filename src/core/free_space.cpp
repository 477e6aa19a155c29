#include "free_space.h"

#include <cmath>
#include <stdexcept>

namespace canopy_mcl {

FreeSpace::FreeSpace(const CanopyMap& map, double heading_min, double heading_max)
    : width_(map.width()), height_(map.height()), resolution_(map.resolution), origin_x_(map.origin_x),
      origin_y_(map.origin_y), heading_min_(heading_min), heading_max_(heading_max) {
  bits_.assign((cells() + 63) / 64, 0);
  for (int row = 0; row < height_; ++row) {
    const uint8_t* p = map.image.ptr<uint8_t>(height_ - 1 - row);
    for (int col = 0; col < width_; ++col)
      if (p[col] == kMapFree) {
        const size_t k = static_cast<size_t>(row) * width_ + col;
        bits_[k / 64] |= uint64_t{1} << (k % 64);
        ++free_cells_;
      }
  }
  if (free_cells_ == 0) throw std::invalid_argument("Localizer: the map has no free cell: nowhere for the robot");
}

bool FreeSpace::isFree(double x, double y) const {
  const double res = resolution_;
  const double cx = std::floor((x - origin_x_) / res), cy = std::floor((y - origin_y_) / res);
  if (!(cx >= 0 && cy >= 0 && cx < width_ && cy < height_)) return false;
  return freeCell(static_cast<uint64_t>(cy) * width_ + static_cast<uint64_t>(cx));
}

}  // namespace canopy_mcl
