#pragma once
// A voxel grid as sortable keys: the unorganised normals and the segmenters' majority filter
// sort points by the key of their cell so that each cell is a contiguous run, then visit the
// cells around a point by key.

#include <cmath>
#include <cstdint>

namespace stevedore {

struct VoxelGrid {
  double cell = 0;  ///< edge [m]; > 0

  /// The cell index of a coordinate along one axis.
  int64_t Coord(float v) const { return static_cast<int64_t>(std::floor(v / cell)); }

  /// One key per cell: 21 bits per axis, offset by 2^20. Cells 2^21 apart share a key (at a
  /// 1 mm cell, 2 km apart), so callers keep the distance test on every point.
  static uint64_t Key(int64_t x, int64_t y, int64_t z) {
    const uint64_t ox = static_cast<uint64_t>(x + (1 << 20)) & 0x1FFFFF;
    const uint64_t oy = static_cast<uint64_t>(y + (1 << 20)) & 0x1FFFFF;
    const uint64_t oz = static_cast<uint64_t>(z + (1 << 20)) & 0x1FFFFF;
    return (ox << 42) | (oy << 21) | oz;
  }

  uint64_t KeyOf(float x, float y, float z) const { return Key(Coord(x), Coord(y), Coord(z)); }
};

}  // namespace stevedore
