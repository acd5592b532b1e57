#include "vision/scan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vision/scan_views.hpp"

namespace stevedore {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool AllNaN(const pcl::PointXYZ& p) {
  return std::isnan(p.x) && std::isnan(p.y) && std::isnan(p.z);
}

TEST(Scan, DefaultIsEmptyAndValid) {
  Scan scan;
  ASSERT_NE(scan.points, nullptr);
  EXPECT_TRUE(scan.empty());
  EXPECT_EQ(scan.CountValid(), 0u);
  EXPECT_EQ(scan.frame_id, "sensor");
  EXPECT_TRUE(scan.Validate().ok());
}

TEST(Scan, OrganisedFactory) {
  const Scan scan = Scan::Organised(4, 7);
  EXPECT_TRUE(scan.IsOrganised());
  EXPECT_EQ(scan.rows(), 4);
  EXPECT_EQ(scan.cols(), 7);
  EXPECT_EQ(scan.size(), 28u);
  EXPECT_EQ(scan.points->width, 7u);
  EXPECT_EQ(scan.points->height, 4u);
  EXPECT_FALSE(scan.points->is_dense);
  ASSERT_EQ(scan.status.size(), 28u);
  for (size_t i = 0; i < scan.size(); ++i) {
    EXPECT_TRUE(AllNaN((*scan.points)[i]));
    EXPECT_EQ(scan.status[i], ReturnStatus::kNoEcho);
    EXPECT_FALSE(scan.IsValid(i));
  }
  EXPECT_FALSE(scan.HasIntensity() || scan.HasRgb() || scan.HasLabel());
  EXPECT_TRUE(scan.profiles.empty());
  EXPECT_TRUE(scan.Validate().ok());
  // Cell (row, col) is points->at(col, row), index row * cols + col.
  Scan s = Scan::Organised(3, 5);
  s.points->at(4, 2) = pcl::PointXYZ(1, 2, 3);
  EXPECT_EQ((*s.points)[2 * 5 + 4].z, 3.0f);
}

TEST(Scan, UnorganisedFactory) {
  const Scan scan = Scan::Unorganised(5);
  EXPECT_FALSE(scan.IsOrganised());
  EXPECT_EQ(scan.rows(), 1);
  EXPECT_EQ(scan.cols(), 5);
  EXPECT_TRUE(scan.status.empty());
  for (size_t i = 0; i < scan.size(); ++i) EXPECT_TRUE(AllNaN((*scan.points)[i]));
  EXPECT_EQ(scan.CountValid(), 0u);
  EXPECT_TRUE(scan.Validate().ok());
  EXPECT_TRUE(Scan::Unorganised(0).empty());
}

TEST(Scan, IsValidWithAndWithoutStatus) {
  Scan scan = Scan::Unorganised(4);
  (*scan.points)[0] = pcl::PointXYZ(1, 2, 3);
  (*scan.points)[1] = pcl::PointXYZ(1, kNaN, 3);  // one NaN coordinate is enough
  (*scan.points)[2] = pcl::PointXYZ(std::numeric_limits<float>::infinity(), 0, 0);
  // Without status: finiteness decides.
  EXPECT_TRUE(scan.IsValid(0));
  EXPECT_FALSE(scan.IsValid(1));
  EXPECT_FALSE(scan.IsValid(2));
  EXPECT_FALSE(scan.IsValid(3));
  EXPECT_EQ(scan.CountValid(), 1u);
  // With status: a non-valid status wins over finite coordinates; kValid still needs them.
  scan.status = {ReturnStatus::kDazzled, ReturnStatus::kValid, ReturnStatus::kValid,
                 ReturnStatus::kValid};
  EXPECT_FALSE(scan.IsValid(0));
  EXPECT_FALSE(scan.IsValid(1));
  EXPECT_EQ(scan.CountValid(), 0u);
  scan.status[0] = ReturnStatus::kValid;
  EXPECT_TRUE(scan.IsValid(0));
}

TEST(Scan, InvalidateCreatesStatusOnDemand) {
  Scan scan = Scan::Unorganised(3);
  (*scan.points)[0] = pcl::PointXYZ(1, 2, 3);
  (*scan.points)[1] = pcl::PointXYZ(4, 5, 6);
  scan.points->is_dense = true;
  scan.Invalidate(1, ReturnStatus::kOutOfRange);
  ASSERT_EQ(scan.status.size(), 3u);
  EXPECT_EQ(scan.status[0], ReturnStatus::kValid);
  EXPECT_EQ(scan.status[1], ReturnStatus::kOutOfRange);
  EXPECT_EQ(scan.status[2], ReturnStatus::kInvalid);  // was NaN before: reason unknown
  EXPECT_TRUE(AllNaN((*scan.points)[1]));
  EXPECT_FALSE(scan.points->is_dense);
  EXPECT_EQ(scan.CountValid(), 1u);
  EXPECT_TRUE(scan.Validate().ok());
  // Again, with status present: only that point changes.
  scan.Invalidate(0, ReturnStatus::kDazzled);
  EXPECT_EQ(scan.status[0], ReturnStatus::kDazzled);
  EXPECT_EQ(scan.status[1], ReturnStatus::kOutOfRange);
  EXPECT_EQ(scan.CountValid(), 0u);
}

TEST(Scan, ValidateNamesEachViolation) {
  auto good = [] {
    Scan s = Scan::Organised(2, 3);
    s.intensity.assign(6, 0.0f);
    s.rgb.assign(6, Rgb{});
    s.label.assign(6, 0);
    s.profiles.resize(2);
    (*s.points)[0] = pcl::PointXYZ(1, 2, 3);
    s.status[0] = ReturnStatus::kValid;
    return s;
  };
  ASSERT_TRUE(good().Validate().ok()) << good().Validate().ToString();
  auto expect = [](const Scan& s, const std::string& part) {
    const Status st = s.Validate();
    EXPECT_FALSE(st.ok()) << part;
    EXPECT_EQ(st.code(), StatusCode::kInternal);
    EXPECT_NE(st.message().find(part), std::string::npos) << st.message();
  };
  {
    Scan s = good();
    s.points = nullptr;
    expect(s, "null");
  }
  {
    Scan s = good();
    s.points->width = 4;
    expect(s, "width 4 x height 2 != 6");
  }
  {
    Scan s = good();
    s.intensity.resize(5);
    expect(s, "intensity has 5 entries for 6 points");
  }
  {
    Scan s = good();
    s.rgb.resize(7);
    expect(s, "rgb has 7");
  }
  {
    Scan s = good();
    s.label.resize(1);
    expect(s, "label has 1");
  }
  {
    Scan s = good();
    s.status.resize(2);
    expect(s, "status has 2");
  }
  {
    Scan s = good();
    s.profiles.resize(3);
    expect(s, "profiles has 3 entries for 2 rows");
  }
  {
    Scan s = good();
    s.status[0] = ReturnStatus::kNoEcho;  // finite point with a non-valid status
    expect(s, "point 0 is no_echo but has finite coordinates");
  }
}

TEST(Scan, ReturnStatusNames) {
  EXPECT_STREQ(ReturnStatusName(ReturnStatus::kValid), "valid");
  EXPECT_STREQ(ReturnStatusName(ReturnStatus::kNoEcho), "no_echo");
  EXPECT_STREQ(ReturnStatusName(ReturnStatus::kOutOfRange), "out_of_range");
  EXPECT_STREQ(ReturnStatusName(ReturnStatus::kDazzled), "dazzled");
  EXPECT_STREQ(ReturnStatusName(ReturnStatus::kInvalid), "invalid");
}

TEST(Scan, ProfileEqualityTreatsNanAsEqual) {
  ProfileInfo a, b;
  EXPECT_EQ(a, b);  // NaN sweep fields
  b.sweep_angle_rad = 0.5;
  EXPECT_FALSE(a == b);
  a.sweep_angle_rad = 0.5;
  EXPECT_EQ(a, b);
  a.encoder_ticks = 3;
  EXPECT_FALSE(a == b);
}

TEST(ScanViews, AsMatSharesMemory) {
  Scan scan = Scan::Organised(2, 3);
  for (size_t i = 0; i < scan.size(); ++i)
    (*scan.points)[i] = pcl::PointXYZ(static_cast<float>(i), 10.0f + i, 20.0f + i);
  cv::Mat m = AsMat(scan);
  ASSERT_EQ(m.rows, 6);
  ASSERT_EQ(m.cols, 3);
  EXPECT_EQ(m.type(), CV_32F);
  EXPECT_EQ(m.step[0], sizeof(pcl::PointXYZ));
  EXPECT_EQ(m.ptr<float>(0), scan.points->points[0].data);  // no copy
  EXPECT_EQ(m.at<float>(4, 1), 14.0f);
  m.at<float>(5, 2) = -1.0f;  // writes through
  EXPECT_EQ((*scan.points)[5].z, -1.0f);
  EXPECT_TRUE(AsMat(Scan{}).empty());
}

TEST(ScanViews, AsEigenSharesMemory) {
  Scan scan = Scan::Unorganised(4);
  for (size_t i = 0; i < scan.size(); ++i)
    (*scan.points)[i] = pcl::PointXYZ(1.0f * i, 2.0f * i, 3.0f * i);
  const auto map = AsEigen(scan);
  ASSERT_EQ(map.rows(), 3);
  ASSERT_EQ(map.cols(), 4);
  EXPECT_EQ(map.data(), scan.points->points[0].data);  // no copy
  EXPECT_EQ(map(2, 3), 9.0f);
  EXPECT_EQ(map.col(1), Eigen::Vector3f(1, 2, 3));
  (*scan.points)[3].x = 42.0f;  // the map sees the change
  EXPECT_EQ(map(0, 3), 42.0f);
  EXPECT_EQ(AsEigen(Scan{}).cols(), 0);
}

}  // namespace
}  // namespace stevedore
