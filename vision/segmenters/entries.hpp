#pragma once
// Internal: the registry entry of each implemented segmenter (defined beside its algorithm).

#include "vision/segmenters/param_table.hpp"

namespace stevedore::segmenters {

Entry RansacEntry();
Entry RegionGrowingEntry();
Entry ConditionalEuclideanEntry();
Entry DifferenceOfNormalsEntry();
Entry SupervoxelEntry();
Entry ColorRegionGrowingEntry();
Entry GrgEntry();
Entry GraphSegmentationEntry();
Entry SegmentGrowingEntry();

}  // namespace stevedore::segmenters
