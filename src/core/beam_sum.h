// The inner loops of the likelihood field (likelihood_field.cpp): for one pose, the cells under a
// scan's beam end points, and the sum of the p^3 terms at those cells. Each comes in two versions
// of one computation: plain C++ for every CPU, and AVX2 (the cells of 8 beams at a time) chosen
// at run time. Both give the same cells, and the sum adds beam i into lane i % 8 and the 8 lanes
// in one fixed order, so a filter run gives the same bits on every CPU.
#pragma once

#include <cstdint>

namespace canopy_mcl::beam_sum {

struct Beams {
  const float* col;  // end points in the sensor frame, in cells, padded to a multiple of 8
  const float* row;  // (the padding is any point within the reach)
  int n;             // beams, without the padding
};

struct Field {
  const uint8_t* q;  // distance steps, row-major, `stride` cells a row
  int stride, rows;
  uint8_t outside;   // the step beyond the field
  // Optional (null: unused): one bit per kFarBlock x kFarBlock cells, set where every cell of
  // the block is at `outside`, row-major, `far_stride` blocks a row, with q[0] at `outside`
  // too. The AVX2 sum reads a beam in such a block from q[0], a cell always in cache, instead
  // of its own: the same value, but a lost filter's particles spread over a sparse map (the
  // trunks') miss the cache on most of their cells otherwise.
  const uint32_t* far = nullptr;
  int far_stride = 0;
};
constexpr int kFarShift = 3;  // blocks of 8 x 8 cells: a 4000 x 3500 map's bits are 28 KiB
constexpr int kFarBlock = 1 << kFarShift;

// The sensor at (pc, pr) cells of the field with heading (c, s); beam i's end point is at
//   col = pc + (c * col_i - s * row_i), row = pr + (s * col_i + c * row_i),
// its cell row * stride + col, each truncated.
struct Sensor {
  float pc, pr, c, s;
};

// Sum over the beams of term_of_q[step at the end point's cell].
// sumInside: every end point lies at least a cell inside the field (the caller checks);
// sumChecked: any pose, end points beyond the field take `outside`.
float sumInside(const Field& f, const Beams& b, const Sensor& at, const float* term_of_q);
float sumChecked(const Field& f, const Beams& b, const Sensor& at, const float* term_of_q);

// The cells of beams [first, first + count), count <= kChunk and first a multiple of 8, into
// cell[0..count) (and up to the next multiple of 8); cellsChecked gives -1 beyond the field.
constexpr int kChunk = 256;
void cellsInside(const Field& f, const Beams& b, const Sensor& at, int first, int count, int* cell);
void cellsChecked(const Field& f, const Beams& b, const Sensor& at, int first, int count, int* cell);

// Whether the *Inside functions run the AVX2 version: by default where the CPU has it.
// useAvx2(false) selects the plain version (the benchmark's baseline and the test that both
// agree); returns whether the AVX2 version now runs.
bool usesAvx2();
bool useAvx2(bool yes);

// Whether the AVX2 sum reads Field::far where it is given (by default yes); useFarBlocks(false)
// is the benchmark's baseline. The weights are the same bits either way.
bool usesFarBlocks();
void useFarBlocks(bool yes);

}  // namespace canopy_mcl::beam_sum
