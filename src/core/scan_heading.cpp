#include "canopy_mcl/scan_heading.h"

#include <stdexcept>

#include "canopy_mcl/motion_model.h"

namespace canopy_mcl {

HeadingSource parseHeadingSource(const std::string& name) {
  if (name == "auto") return HeadingSource::kAuto;
  if (name == "marker") return HeadingSource::kMarker;
  if (name == "tf") return HeadingSource::kTf;
  if (name == "image_axes") return HeadingSource::kImageAxes;
  throw std::invalid_argument("heading source must be auto, marker, tf or image_axes, got '" + name + "'");
}

const char* toString(HeadingSource s) {
  switch (s) {
    case HeadingSource::kAuto: return "auto";
    case HeadingSource::kMarker: return "marker";
    case HeadingSource::kTf: return "tf";
    case HeadingSource::kImageAxes: return "image_axes";
  }
  return "?";
}

ScanHeading::ScanHeading(HeadingSource source, double hold_s) : source_(source), hold_s_(hold_s) {
  if (!(hold_s >= 0) || !std::isfinite(hold_s))
    throw std::invalid_argument("ScanHeading: hold_s must be a finite number >= 0");
}

std::optional<ResolvedHeading> ScanHeading::resolve(double t, const HeadingInputs& in) {
  if (source_ == HeadingSource::kImageAxes) return ResolvedHeading{0.0, "image axes"};
  if (last_t_ && t < *last_t_) last_.reset(), last_t_.reset();  // time went back: a new run
  const bool recent = last_ && last_t_ && t - *last_t_ <= hold_s_;
  std::optional<ResolvedHeading> out;
  const bool marker = source_ == HeadingSource::kAuto || source_ == HeadingSource::kMarker;
  const bool tf = source_ == HeadingSource::kAuto || source_ == HeadingSource::kTf;
  if (marker && std::isfinite(in.marker_heading)) {
    out = ResolvedHeading{angleDiff(in.marker_heading, 0), "marker"};
  } else if (marker && std::isfinite(in.marker_axis) && recent) {
    const double a = angleDiff(in.marker_axis, 0), b = angleDiff(in.marker_axis + M_PI, 0);
    out = ResolvedHeading{std::abs(angleDiff(a, *last_)) <= std::abs(angleDiff(b, *last_)) ? a : b, "marker axis"};
  } else if (tf && in.tf && std::isfinite(*in.tf)) {
    out = ResolvedHeading{angleDiff(*in.tf, 0), "tf"};
  }
  if (out) last_ = out->heading, last_t_ = t;
  return out;
}

}  // namespace canopy_mcl
