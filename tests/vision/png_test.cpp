// WritePng (vision/io/png.hpp) against OpenCV's own decoder: every supported layout comes back
// bit for bit, channel order included; unsupported input is refused with the file named.
#include "vision/io/png.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

namespace stevedore {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("stevedore_png_" + name)).string();
}

cv::Mat Pattern(int type, int rows, int cols) {
  cv::Mat m(rows, cols, type);
  cv::randu(m, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  return m;
}

void ExpectRoundTrip(const cv::Mat& image, const std::string& name) {
  const std::string path = TempPath(name);
  ASSERT_TRUE(WritePng(image, path).ok());
  const cv::Mat back = cv::imread(path, cv::IMREAD_UNCHANGED);
  std::filesystem::remove(path);
  ASSERT_FALSE(back.empty()) << name;
  ASSERT_EQ(back.type(), image.type()) << name;
  ASSERT_EQ(back.size(), image.size()) << name;
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0) << name;
}

TEST(Png, EveryLayoutRoundTripsThroughOpenCvsDecoder) {
  ExpectRoundTrip(Pattern(CV_8UC1, 37, 53), "grey8.png");
  ExpectRoundTrip(Pattern(CV_8UC3, 20, 31), "bgr8.png");
  ExpectRoundTrip(Pattern(CV_8UC4, 9, 17), "bgra8.png");
  ExpectRoundTrip(Pattern(CV_16UC1, 12, 40), "grey16.png");
  ExpectRoundTrip(Pattern(CV_16UC3, 5, 7), "bgr16.png");
}

TEST(Png, ChannelOrderIsOpenCvs) {
  cv::Mat3b red(4, 4, cv::Vec3b(0, 0, 255));  // BGR: pure red
  const std::string path = TempPath("red.png");
  ASSERT_TRUE(WritePng(red, path).ok());
  const cv::Mat rgb = cv::imread(path, cv::IMREAD_UNCHANGED);
  std::filesystem::remove(path);
  ASSERT_EQ(rgb.type(), CV_8UC3);
  EXPECT_EQ(rgb.at<cv::Vec3b>(2, 2), cv::Vec3b(0, 0, 255));
}

TEST(Png, RegionOfInterestWithItsStride) {
  const cv::Mat big = Pattern(CV_8UC3, 40, 60);
  ExpectRoundTrip(big(cv::Rect(7, 5, 23, 11)), "roi.png");
}

TEST(Png, RefusesWhatItCannotWriteAndNamesTheFile) {
  const Status empty = WritePng(cv::Mat(), "/tmp/x.png");
  EXPECT_EQ(empty.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(empty.message().find("/tmp/x.png"), std::string::npos);
  const Status floats = WritePng(cv::Mat1f(3, 3, 0.5f), "/tmp/f.png");
  EXPECT_EQ(floats.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(floats.message().find("32-bit float"), std::string::npos) << floats.message();
  const Status two = WritePng(cv::Mat(3, 3, CV_8UC2, cv::Scalar(1, 2)), "/tmp/two.png");
  EXPECT_EQ(two.code(), StatusCode::kInvalidArgument);
  const Status nowhere = WritePng(cv::Mat1b(3, 3, uint8_t{7}), "/nonexistent/dir/p.png");
  EXPECT_EQ(nowhere.code(), StatusCode::kDataLoss);
  EXPECT_NE(nowhere.message().find("/nonexistent/dir/p.png"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists("/nonexistent/dir/p.png.tmp"));
}

}  // namespace
}  // namespace stevedore
