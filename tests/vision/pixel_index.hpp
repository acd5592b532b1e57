#pragma once
// Test scenes built point by point: the projection's pixel -> points index for them.

#include <cstdint>
#include <vector>

#include "vision/detect/projection.hpp"

namespace stevedore {

/// Point i lands in pixel pixel[i] (row * cols + col), unoccluded: fills img.point_pixel,
/// point_front, the CSR pixel_offsets / pixel_points (points in index order within a pixel)
/// and projected, as ProjectZNormals leaves them.
inline void IndexPixels(ZNormalImage& img, const std::vector<int32_t>& pixel, int rows, int cols) {
  img.point_pixel = pixel;
  img.point_front.assign(pixel.size(), 1);
  img.pixel_offsets.assign(static_cast<size_t>(rows) * cols + 1, 0);
  for (int32_t p : pixel) ++img.pixel_offsets[static_cast<size_t>(p) + 1];
  for (size_t p = 1; p < img.pixel_offsets.size(); ++p)
    img.pixel_offsets[p] += img.pixel_offsets[p - 1];
  std::vector<uint32_t> next(img.pixel_offsets.begin(), img.pixel_offsets.end() - 1);
  img.pixel_points.resize(pixel.size());
  for (size_t i = 0; i < pixel.size(); ++i)
    img.pixel_points[next[static_cast<size_t>(pixel[i])]++] = static_cast<uint32_t>(i);
  img.projected = pixel.size();
}

}  // namespace stevedore
