#include "canopy_mcl/recovery.h"

#include <algorithm>

namespace canopy_mcl {

void Recovery::observe(double fit) {
  if (!started_) return;
  if (w_slow_ == 0) w_slow_ = fit;
  else w_slow_ += alpha_slow_ * (fit - w_slow_);
  if (w_fast_ == 0) w_fast_ = fit;
  else w_fast_ += alpha_fast_ * (fit - w_fast_);
}

double Recovery::randomShare() const {
  if (alpha_slow_ <= 0 || w_slow_ <= 0) return 0.0;
  return std::max(0.0, 1.0 - w_fast_ / ((1.0 - min_drop_) * w_slow_));
}

}  // namespace canopy_mcl
