#pragma once
// Writes a simulation to a directory (docs/ground-truth.md lists the files):
//   scan.ply              organised: valid cells only, with row/col and the profile element
//   scan_unorganised.ply  the same points in the same order, without row/col
//   ground_truth.json     boxes, planes, sensor pose
//   labels_instance.bin   uint32 LE per point in the order of the two PLY files
//   labels_plane.bin      likewise, plane ids
//   range.png, intensity.png, truth.png   pictures (left of the image = left in the container;
//                         range.png with a colour bar in metres at its right)

#include <string>

#include "core/status.hpp"
#include "sim/simulator.hpp"

namespace stevedore::sim {

Status WriteSimulation(const SimResult& result, const std::string& dir);

/// A few lines a person can read: scene, points, boxes, timings.
std::string Summary(const SimResult& result);

/// Indices of the valid cells in row-major order: the point order of the files written above.
std::vector<size_t> ValidIndices(const Scan& scan);
/// The same indices in an order drawn from `seed` (mt19937_64, std::shuffle): an upload that
/// does not keep the sweep's order.
std::vector<size_t> ShuffledValidIndices(const Scan& scan, uint64_t seed);

/// The points `keep` of `scan` (indices into it, in that order) as an unorganised scan with
/// their intensity and colour: what a file or a gRPC upload without the grid carries.
Scan Unorganise(const Scan& scan, const std::vector<size_t>& keep);

}  // namespace stevedore::sim
