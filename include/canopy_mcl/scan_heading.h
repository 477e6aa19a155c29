// The robot's heading in a low-altitude image, which turns a virtual scan from the image's axes
// into the robot's frame (VirtualScanner::scan's heading).
//
// Sources, in the order `auto` tries them:
//   marker      the vehicle's marker (vehicle_detector.h): a marker that points forward gives the
//               heading; one that shows only its long axis gives it when a heading from the last
//               hold_s seconds tells front from back (the nearer of axis and axis + pi);
//   tf          the robot's and the camera's compasses: both headings in ENU frames (REP 103),
//               looked up by the caller;
//   image_axes  the robot faces the image's x axis (the paper's virtual vehicle, which never
//               turns): heading 0, always.
// `marker` and `tf` use that source alone. When the chosen sources give nothing, there is no
// heading: the caller publishes no usable scan (a scan laid out in the wrong frame would turn the
// map under the robot).
#pragma once

#include <cmath>
#include <optional>
#include <string>

namespace canopy_mcl {

enum class HeadingSource { kAuto, kMarker, kTf, kImageAxes };

// "auto", "marker", "tf", "image_axes"; throws std::invalid_argument naming the choices.
HeadingSource parseHeadingSource(const std::string& name);
const char* toString(HeadingSource source);

struct HeadingInputs {
  double marker_heading = NAN;  // rad in the image (y up), NaN: the marker shows no front
  double marker_axis = NAN;     // rad in [0, pi), NaN: no marker, or it shows no axis
  std::optional<double> tf;     // rad in the image, from the compasses; nullopt: not available
};

struct ResolvedHeading {
  double heading = 0;           // rad in the image (y up), in (-pi, pi]
  const char* source = "";      // "marker", "marker axis", "tf", "image axes"
};

class ScanHeading {
 public:
  explicit ScanHeading(HeadingSource source = HeadingSource::kAuto, double hold_s = 1.0);

  // The heading at time t (s, increasing; a jump back forgets the last heading), or nullopt.
  std::optional<ResolvedHeading> resolve(double t, const HeadingInputs& in);

  HeadingSource source() const { return source_; }

 private:
  HeadingSource source_;
  double hold_s_;
  std::optional<double> last_, last_t_;
};

}  // namespace canopy_mcl
