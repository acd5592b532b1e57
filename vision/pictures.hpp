#pragma once
// Pictures of a detection for people: every stage of the segmentation as an image, and the
// labels as colours on the points; and the pieces a picture needs to be read without its
// program (title, legend, scale bar, colour bar), which the simulator's pictures share. Pure:
// returns images; the caller writes them.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "vision/detect/detect.hpp"
#include "vision/scan.hpp"

namespace stevedore {

/// What boxes.png tells apart, each with its outline colour (PickStateColour).
enum class PickState {
  kNext,      ///< pick rank 1: the robot takes it first
  kLater,     ///< offered, rank > 1
  kBlocked,   ///< a box, not offered (DetectedBox::not_pickable_reason)
  kRejected,  ///< an image region that is no box (Detection::rejected)
};
/// BGR; the legend of boxes.png shows each as a solid swatch of this colour.
cv::Vec3b PickStateColour(PickState state);

/// (file stem, image): znormal, edges, binary, distance, markers, watershed, regions, boxes.
///   boxes:   the boxes over the scan's intensity (the z-normal where the scan has none) in the
///            pile frame as the sensor sees it, outlined by PickState with their pick rank, a
///            title (`frame_name` and the counts), a legend and a scale bar;
///   regions: the final boxes' regions (post-processing, groove split, face merge, grown by
///            geometry.grow_m), each in LabelColour(box id) as in labels.ply; rejected
///            candidates' regions dark red; watershed.png is the regions before all that.
/// `scan` is the detection's input; `frame_name` names it ("out/scene/scan.ply").
std::vector<std::pair<std::string, cv::Mat>> RenderDetectionImages(const Scan& scan,
                                                                   const Detection& detection,
                                                                   const std::string& frame_name);

/// A colour for a label (0 = grey), stable across runs.
cv::Vec3b LabelColour(uint32_t label);

/// The scan's valid points coloured by detection label (unlabelled points grey).
Scan ColourByLabels(const Scan& scan, const std::vector<uint32_t>& labels);

/// A colour map's scale: index 1 shows `value_at_1`, index 255 `value_at_255` (index 0 is kept
/// for "no data", drawn black), in `units`.
struct ColourScale {
  int colormap = cv::COLORMAP_TURBO;  ///< cv::ColormapTypes
  double value_at_1 = 0;
  double value_at_255 = 1;
  std::string label;  ///< what and unit, "range [m]"
};

/// `image` with a vertical colour bar to its right: index 255 at the top, 1 at the bottom,
/// ticks labelled with their values and the scale's label above.
cv::Mat3b WithColourBar(const cv::Mat3b& image, const ColourScale& scale);

/// `image` (of `pixel_size_m` [m]) with a strip below it holding a bar of a round length
/// (100, 200, 500 mm, 1, 2 ... m; the largest up to a fifth of the width) and that length.
cv::Mat3b WithScaleBar(const cv::Mat3b& image, double pixel_size_m);

/// `image` with `title` in a strip above it (widened when the text is wider).
cv::Mat3b WithTitle(const cv::Mat3b& image, const std::string& title);

/// `image` with a strip below it: for each (colour, text) a solid swatch and its text.
cv::Mat3b WithLegend(const cv::Mat3b& image,
                     const std::vector<std::pair<cv::Vec3b, std::string>>& entries);

}  // namespace stevedore
