#pragma once
// Regions of a label image (labels >= 1, 0 = none) as the post-processing and the groove split
// see them: one scan for the statistics of every label, the row extremes and minimum
// rectangle of a pixel list, the face test for the parts of a cut, and the labelling of the
// parts. Pixel lists are in row-major order, as a raster scan of the labels collects them.

#include <opencv2/core.hpp>
#include <vector>

namespace stevedore {

/// One watershed region.
struct ImageSegment {
  int label = 0;  ///< >= 1
  int area_px = 0;
  cv::Rect bbox;            ///< axis-aligned bounding rectangle [px]
  cv::RotatedRect rotated;  ///< minimum-area rectangle [px]
  double fill = 0;          ///< area / rotated rectangle area
};

/// Regions of a label image (labels >= 1), with rectangles and fill, in label order.
std::vector<ImageSegment> DescribeSegments(const cv::Mat1i& labels);

/// The entry DescribeSegments gives for a region `label` whose pixels are `pts`, in row-major
/// order (as a raster scan collects them).
ImageSegment DescribeRegion(int label, const std::vector<cv::Point>& pts);

/// Adds the run of pixels [c, e) of row r to a region's row extremes (per row its leftmost and
/// rightmost pixel, rows in scan order, as DescribeRegion takes them); `has_pixels`: the region
/// already has pixels (a further run in the same row then moves that row's right end).
inline void AddRunToRowExtremes(std::vector<cv::Point>& ex, bool has_pixels, int c, int e, int r) {
  if (has_pixels && ex.back().y == r) {
    if (ex.size() >= 2 && ex[ex.size() - 2].y == r) ex.pop_back();
    ex.push_back({e - 1, r});
  } else {
    ex.push_back({c, r});
    if (e - 1 != c) ex.push_back({e - 1, r});
  }
}

/// The root of x in a union-find forest `parent` (parent[x] == x at a root), halving the path.
int FindRoot(std::vector<int>& parent, int x);

/// What one pass over labels 1..n-1 of a label image gives (ScanLabels): per label its pixel
/// count, coordinate sums and the leftmost and rightmost pixel of each row (one point for a
/// row of one pixel) in row order, and the touching pixel pairs (4-neighbourhood) of every
/// pair of labels. The merge rounds, the slit split and the relabelling of the evidence method
/// work from these and the labels' own rows instead of scanning the whole image again.
struct LabelStats {
  size_t n = 1;  ///< labels 0..n-1 (0 unused)
  std::vector<int> area;
  std::vector<double> sx, sy;  ///< sums of integers: exact, whatever the order
  std::vector<std::vector<cv::Point>> extremes;
  struct Touch {
    int a = 0, b = 0, count = 0;  ///< a < b
  };
  std::vector<Touch> touches;  ///< by (a, b)
};

/// The LabelStats of labels 1..max_label (values outside are no label), in row bands on all
/// cores; the same result as one raster scan.
LabelStats ScanLabels(const cv::Mat1i& labels, int max_label);

/// The row extremes of the union of labels `members` (in row order, as a raster scan of the
/// union gives them).
std::vector<cv::Point> UnionExtremes(const LabelStats& st, const std::vector<int>& members);

/// The minimum-area rectangle of pixels `pts` in row-major order (from the hull of each row's
/// extremes, which is the hull of all of them, at a fraction of the cost: a carton face is
/// ~40 k pixels, ~400 rows).
cv::RotatedRect PixelsMinRect(const std::vector<cv::Point>& pts);

/// Rectangularity of `count` pixels whose minimum rectangle is rr (pixel extents: +1), in
/// [0, 1].
double RectFill(size_t count, const cv::RotatedRect& rr);

/// The test both splits (slits in the evidence method, grooves in
/// vision/detect/groove_split.hpp) put to each part of a cut: >= 16 pixels, the short side of
/// its minimum rectangle >= min_side_px and filling >= min_fill of it.
bool CutPartIsFace(const std::vector<cv::Point>& pts, double min_side_px, double min_fill);

/// After a split: the first part of each region keeps its label, every further part gets the
/// next label above max_label, region by region. parts[k] = the pixel lists region k was cut
/// into. Returns the number of new labels (the cuts).
int LabelCutParts(const std::vector<std::vector<std::vector<cv::Point>>>& parts,
                  int max_label,
                  cv::Mat1i& labels);

}  // namespace stevedore
