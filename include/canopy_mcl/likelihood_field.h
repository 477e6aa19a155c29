// amcl's likelihood-field measurement model on a canopy map, with every cell's distance to the
// canopies' edge precomputed as one byte, so that a beam costs one lookup in the field and one
// in a 256-entry table of the Gaussian term.
//
// The field is built from the map's occupied cells (canopy outlines). The weight of a scan at a
// pose is amcl's: 1 + sum over the used beams of p^3, p = z_hit * exp(-d^2 / 2 sigma_hit^2) +
// z_rand / range_max, d the distance from the beam's end point to the canopies' edge (capped at
// laser_likelihood_max_dist): outside, to the nearest outline; inside a canopy, its depth there.
// amcl measures to the nearest occupied cell's centre, 0 across the whole outline (the one
// difference, see the constructor). Invalid beams (NaN, inf, >= range_max) are skipped.
#pragma once

#include <mrpt/math/TPose2D.h>

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "canopy_mcl/canopy_map.h"

namespace canopy_mcl {

namespace beam_sum {
struct Sensor;
}

struct LikelihoodFieldParams {
  double z_hit = 0.95;       // laser_z_hit
  double z_rand = 0.05;      // laser_z_rand
  double sigma_hit = 0.2;    // laser_sigma_hit, m
  double max_dist = 2.0;     // laser_likelihood_max_dist, m
  int max_beams = 30;        // laser_max_beams: beams used per scan, evenly spread
  // laser_min_range, laser_max_range (m): readings below the one and at or beyond the other are
  // no return; -1 (amcl's default): the scan's own range_min and range_max.
  double min_range = -1.0;
  double max_range = -1.0;
  // amcl's beam skipping (do_beamskip; amcl has it in likelihood_field_prob only, default off):
  // a beam whose end point lies within beam_skip_distance of an outline for less than
  // beam_skip_threshold of the particles' weight sees something the map lacks (a tree planted
  // since the map's flight) and is left out, unless more than beam_skip_error_threshold of the
  // beams would be (then the filter may be wrong, not the map, and every beam counts).
  bool do_beamskip = true;
  double beam_skip_distance = 0.5;         // m
  double beam_skip_threshold = 0.3;
  double beam_skip_error_threshold = 0.9;
};

void validate(const LikelihoodFieldParams& p);

// The beams of one scan that the model uses, in the sensor frame (selectBeams) or the robot's
// (inRobotFrame): the frame whose pose the particles are.
struct ScanBeams {
  std::vector<float> cos, sin, range;
  std::vector<float> end_x, end_y;  // beam end points in the sensor frame (range * cos, sin)
  int total = 0;             // beams in the scan
  double range_max = 0;      // the scan's range_max (for z_rand)
  int size() const { return static_cast<int>(range.size()); }
};

// amcl's beam selection: every (N-1)/(max_beams-1)-th beam of the N, keeping the valid ones.
// Readings below range_min or at or beyond range_max are no return.
ScanBeams selectBeams(const std::vector<float>& ranges, float angle_min, float angle_increment,
                      float range_max, int max_beams, float range_min = 0);

// The beams seen from the robot's frame: end points and directions turned and moved by the
// sensor's pose in it (the mounting; the identity leaves them as they are).
ScanBeams inRobotFrame(ScanBeams beams, const mrpt::math::TPose2D& mounting);

// The beams of `beams` at the indices `keep`, in that order.
ScanBeams subsetOf(const ScanBeams& beams, const std::vector<int>& keep);

// One scan's beams made ready for weighing many poses (LikelihoodField::prepare): the end points
// in map cells, and the p^3 of each of the field's distance steps for this scan's z_rand /
// range_max, so that a beam costs two lookups and an add.
struct PreparedBeams {
  // End points in the sensor frame, in cells; padded with the sensor's own point to a multiple
  // of 8 (the AVX2 sum's width).
  std::vector<float> col, row;
  int beams = 0;                // without the padding
  float reach = 0;              // the farthest end point, in cells
  float term_of_q[256] = {};  // p^3 of each distance step
  int size() const { return beams; }
};

class LikelihoodField {
 public:
  LikelihoodField(const CanopyMap& map, const LikelihoodFieldParams& params = {});

  // `beams` ready for weight(pose, prepared): once per scan, for all the particles.
  PreparedBeams prepare(const ScanBeams& beams) const;
  // The same with another sigma than sigma_hit: a smoother weight, for the global search's
  // coarse stages (global_search.h). Throws std::invalid_argument unless sigma > 0.
  PreparedBeams prepare(const ScanBeams& beams, double sigma) const;

  // amcl's (unnormalized) weight of the beams seen from `pose` (map frame). The sum runs in a
  // fixed order of 8 lanes (AVX2 where the CPU has it), the same bits on every CPU.
  double weight(const mrpt::math::TPose2D& pose, const PreparedBeams& beams) const;
  double weight(const mrpt::math::TPose2D& pose, const ScanBeams& beams) const {
    return weight(pose, prepare(beams));
  }

  // Distance (m) from a map point's cell centre to the canopies' edge (outside or inside),
  // capped at max_dist.
  double distance(double x, double y) const;

  // Beam skipping's count: adds `w` to agree[i] for each beam i whose end point seen from
  // `pose` lies within `within` m of an outline.
  void addAgreement(const mrpt::math::TPose2D& pose, const PreparedBeams& beams, double within, double w,
                    double* agree) const;

  const LikelihoodFieldParams& params() const { return params_; }

  // Whether the AVX2 sum skips the cells of blocks far from every canopy (a sparse map's field;
  // the weights are the same bits either way).
  bool usesFarBlocks() const { return !far_.empty(); }

 private:
  // The sensor at `pose` in cells of the padded field; whether every end point of `beams` lies
  // inside it (then no bounds check is needed).
  bool place(const mrpt::math::TPose2D& pose, const PreparedBeams& beams, beam_sum::Sensor& at) const;
  void markFarBlocks();
  // z_hit * exp(-d^2 / 2 sigma^2) at each of the field's distance steps.
  void hitOfSteps(double sigma, float (&hit)[256]) const;
  PreparedBeams prepare(const ScanBeams& beams, const float (&hit_of_q)[256]) const;

  LikelihoodFieldParams params_;
  int width_ = 0, height_ = 0;
  double resolution_ = 0, inv_resolution_ = 0, origin_x_ = 0, origin_y_ = 0;
  // The field extends kPad cells beyond the map on every side (at kOutside), so that the beams
  // of a particle at least a scan's reach inside the padded field need no bounds check.
  static constexpr int kPad = 256;
  int stride_ = 0, padded_rows_ = 0;
  // Per cell, rows from the bottom (y up): the distance to the canopies' edge in steps of
  // max_dist / 255 (well below a map cell), one byte a cell: a quarter of floats' size, so a
  // large map's field stays in the CPU's cache while a global search's particles read it all
  // over.
  // In 2 MiB pages where the kernel allows it (madvise): a global search's particles look up
  // cells all over the field, and with 4 KiB pages most lookups also missed the TLB.
  struct FreeBytes {
    void operator()(uint8_t* p) const { std::free(p); }
  };
  std::unique_ptr<uint8_t[], FreeBytes> dist_q_;
  // One bit per 8 x 8 cells, set where all are at kOutside (beam_sum::Field::far); kept where
  // at least kFarShareToUse of the blocks are (markFarBlocks says why).
  std::vector<uint32_t> far_;
  int far_stride_ = 0;
  static constexpr double kFarShareToUse = 0.75;
  float hit_of_q_[256] = {};  // z_hit * exp(-d^2 / 2 sigma^2) of each step
  double step_ = 0;           // m per step
  static constexpr uint8_t kOutside = 255;  // beyond the map: d = max_dist
};

}  // namespace canopy_mcl
