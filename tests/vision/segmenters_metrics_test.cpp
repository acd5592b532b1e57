#include <gtest/gtest.h>

#include <vector>

#include "vision/segmenters/metrics.hpp"

namespace stevedore {
namespace {

/// `sizes[k]` points of truth label k + 1, in order.
std::vector<uint32_t> Truth(const std::vector<int>& sizes) {
  std::vector<uint32_t> t;
  for (size_t k = 0; k < sizes.size(); ++k)
    t.insert(t.end(), sizes[k], static_cast<uint32_t>(k + 1));
  return t;
}

TEST(SegmentationMetrics, DefaultsValidateAndBadThresholdIsNamed) {
  EXPECT_TRUE(SegmentationMetricsParams{}.Validate().ok());
  SegmentationMetricsParams p;
  p.overlap_threshold = 0.5;
  const Status s = p.Validate();
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("metrics.overlap_threshold = 0.5"), std::string::npos) << s.message();
  EXPECT_FALSE(SegmentationMetrics{}.status.ok()) << "default result must say: not run";
}

TEST(SegmentationMetrics, PerfectSegmentationUnderAnyLabelNames) {
  const auto truth = Truth({100, 50, 30});
  std::vector<uint32_t> pred = truth;
  for (auto& l : pred) l = 10 + 7 * l;  // different label values
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok()) << m.status.ToString();
  EXPECT_EQ(m.evaluated_points, 180u);
  EXPECT_DOUBLE_EQ(m.pointwise_accuracy, 1.0);
  EXPECT_EQ(m.paired, 3);
  EXPECT_EQ(m.hoover.correct, 3);
  EXPECT_EQ(m.hoover.over + m.hoover.under + m.hoover.missed + m.hoover.noise, 0);
  EXPECT_DOUBLE_EQ(m.noisy_ratio, 0.0);
  EXPECT_EQ(m.table2.surfaces, 3);
  EXPECT_EQ(m.table2.correct, 3);
  EXPECT_DOUBLE_EQ(m.table2.r, 1.0);
}

TEST(SegmentationMetrics, OverSegmentation) {
  const auto truth = Truth({100, 100});
  std::vector<uint32_t> pred = truth;
  for (int i = 0; i < 50; ++i) pred[static_cast<size_t>(i)] = 9;  // region 1 split 50/50
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.hoover.correct, 1);
  EXPECT_EQ(m.hoover.over, 1);
  EXPECT_EQ(m.hoover.over_pieces, 2);
  EXPECT_EQ(m.table2.over, 1);
  EXPECT_EQ(m.table2.correct, 1);
  // 001 pairing: region 1 pairs with one half only.
  EXPECT_DOUBLE_EQ(m.pointwise_accuracy, 150.0 / 200.0);
}

TEST(SegmentationMetrics, UnderSegmentationCountsNMinusOneFalse) {
  const auto truth = Truth({100, 100, 100, 80});
  std::vector<uint32_t> pred(truth.size(), 1);  // regions 1-3 merged into one
  for (size_t i = 300; i < truth.size(); ++i) pred[i] = 2;
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.hoover.under, 1);
  EXPECT_EQ(m.hoover.under_truth, 3);
  EXPECT_EQ(m.hoover.correct, 1);
  EXPECT_EQ(m.table2.under, 2);    // 3 surfaces merged: 2 false
  EXPECT_EQ(m.table2.correct, 2);  // region 4, and the merge's remaining surface
  EXPECT_DOUBLE_EQ(m.table2.r, 0.5);
}

TEST(SegmentationMetrics, ReproducesTable2RowOf003) {
  // "kitchen close": 23 surfaces, 21 correct, 1 over-, 1 under-segmented, R = 91.3 %.
  std::vector<int> sizes(23, 40);
  const auto truth = Truth(sizes);
  std::vector<uint32_t> pred = truth;
  for (size_t i = 0; i < 20; ++i) pred[i] = 100;  // surface 1 split in two halves
  for (size_t i = 40; i < 80; ++i) pred[i] = 3;   // surface 2 merged into surface 3's segment
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.table2.surfaces, 23);
  EXPECT_EQ(m.table2.correct, 21);
  EXPECT_EQ(m.table2.over, 1);
  EXPECT_EQ(m.table2.under, 1);
  EXPECT_NEAR(m.table2.r * 100, 91.3, 0.05);
}

TEST(SegmentationMetrics, MissedNoiseAndNoisyRatio) {
  const auto truth = Truth({100, 100, 100});
  std::vector<uint32_t> pred = truth;
  for (size_t i = 100; i < 200; ++i) pred[i] = 0;  // region 2 unlabelled
  for (size_t i = 200; i < 240; ++i) pred[i] = 0;  // region 3: 60 % in one segment, rest 0
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.hoover.correct, 1);
  EXPECT_EQ(m.hoover.missed, 2);  // region 2 (empty) and region 3 (60 % < T)
  EXPECT_EQ(m.hoover.noise, 1);   // the 60-point segment
  EXPECT_EQ(m.unlabelled_points, 140u);
  EXPECT_DOUBLE_EQ(m.noisy_ratio, 140.0 / 300.0);
  EXPECT_EQ(m.table2.missed, 2);
  EXPECT_EQ(m.table2.correct, 1);
  EXPECT_NEAR(m.pointwise_accuracy, 160.0 / 300.0, 1e-12);
}

TEST(SegmentationMetrics, DebrisCountsAsOverSegmentationWhenItCoversTheRegion) {
  // Hoover: pieces each (almost) inside one true region that together cover >= T of it.
  const auto truth = Truth({100});
  std::vector<uint32_t> pred(100);
  for (size_t i = 0; i < 100; ++i) pred[i] = static_cast<uint32_t>(1 + i / 20);  // 5 pieces
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.hoover.over, 1);
  EXPECT_EQ(m.hoover.over_pieces, 5);
  EXPECT_EQ(m.hoover.noise, 0);
}

TEST(SegmentationMetrics, PointsWithoutTruthAreIgnored) {
  std::vector<uint32_t> truth = Truth({100, 100});
  std::vector<uint32_t> pred = truth;
  truth.insert(truth.end(), 500, 0);  // e.g. veil points
  pred.insert(pred.end(), 500, 1);    // predicted into segment 1: must not hurt it
  const auto m = EvaluateSegmentation(pred, truth);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.evaluated_points, 200u);
  EXPECT_EQ(m.hoover.correct, 2);
  EXPECT_DOUBLE_EQ(m.pointwise_accuracy, 1.0);
}

TEST(SegmentationMetrics, SmallTrueSegmentsCanBeLeftOut) {
  const auto truth = Truth({100, 100, 5});
  std::vector<uint32_t> pred = truth;
  for (size_t i = 200; i < 205; ++i) pred[i] = 0;  // the 5-point sliver is not found
  SegmentationMetricsParams p;
  EXPECT_EQ(EvaluateSegmentation(pred, truth, p).hoover.missed, 1);
  p.min_truth_points = 10;
  const auto m = EvaluateSegmentation(pred, truth, p);
  ASSERT_TRUE(m.status.ok());
  EXPECT_EQ(m.truth_segments, 2);
  EXPECT_EQ(m.evaluated_points, 200u);
  EXPECT_EQ(m.hoover.missed, 0);
  EXPECT_DOUBLE_EQ(m.table2.r, 1.0);
  p.min_truth_points = -1;
  EXPECT_EQ(p.Validate().code(), StatusCode::kOutOfRange);
}

TEST(SegmentationMetrics, BadInput) {
  EXPECT_EQ(EvaluateSegmentation({1, 2}, {1}).status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EvaluateSegmentation({1, 2}, {0, 0}).status.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(EvaluateSegmentation({}, {}).status.code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace stevedore
