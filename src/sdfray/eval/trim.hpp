// Trimming a chain of smooth unions of spheres over a box, exactly or within a tolerance.
//
// A cell's tape (eval/spatial.hpp) comes from interval arithmetic, which bounds each value over
// the cell on its own. Along a chain of smooth unions that keeps most of the chain: whether a
// sphere's join can matter depends on the difference between its distance and the running
// value, and two intervals as wide as the cell say little about a difference that hardly
// varies across it. So a sphere cloud's cells keep long "approaching tails": spheres far from
// the cell, each nearer than the one before, each within the blend of the running value.
//
// trim_chain bounds the chain over the box in affine forms (a value, a gradient and an error
// interval: the distance to a sphere is nearly linear across a cell far from its centre), so
// that the difference of two forms cancels what they share. Then
//   - a join where the new sphere lies below the running value by the blend k or more
//     everywhere restarts the chain: everything before it can go;
//   - a join where it lies above the running value by k or more changes nothing: the sphere
//     can go;
// and the trimmed chain computes the same floats as the chain at every point of the box (the
// smooth minimum's float formula gives the smaller side exactly where the sides are k or
// more apart, and the forms hold the float values, rounding included).
#pragma once

#include <cstdint>
#include <vector>

#include "sdfray/eval/interval.hpp"
#include "sdfray/ir/tape.hpp"

namespace sdfray {

// trim_chain's workspace (kept between calls, so that it does not allocate once grown).
struct TrimWork {
  std::vector<uint32_t> dist3;
  std::vector<uint8_t> keep;
  std::vector<double> t_lo, t_hi, forms;
};

// `tape`: a chain of smooth unions of spheres (SphereChain, eval/batch.hpp), perhaps ending in a
// cap; `box`: x, y and z intervals. When spheres can go, the shorter chain goes into *out and
// the result is true; otherwise false, and *out is left alone. `out` must not be `&tape`.
bool trim_chain(const Tape& tape, const Interval box[3], TrimWork& work, Tape* out);

}  // namespace sdfray
