#include "vision/segmenters/color_region_growing.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

#include "core/parallel.hpp"
#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

/// RGB -> HSV, each in [0, 1] (H = hue / 360 deg).
std::array<float, 3> Hsv(const Rgb& c) {
  const float r = c.r / 255.0f, g = c.g / 255.0f, b = c.b / 255.0f;
  const float mx = std::max({r, g, b}), mn = std::min({r, g, b}), d = mx - mn;
  float h = 0;
  if (d > 0) {
    if (mx == r)
      h = std::fmod((g - b) / d, 6.0f);
    else if (mx == g)
      h = (b - r) / d + 2.0f;
    else
      h = (r - g) / d + 4.0f;
    h /= 6.0f;
    if (h < 0) h += 1.0f;
  }
  return {h, mx > 0 ? d / mx : 0.0f, mx};
}

struct PointFeatures {
  Eigen::Vector3f normal = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  float curvature = std::numeric_limits<float>::quiet_NaN();
  std::array<float, 9> moments{};  ///< mean H S V, std H S V, cbrt(third moment) H S V
  float unstable = std::numeric_limits<float>::infinity();
};

}  // namespace

const ParamTable<ColorRegionGrowingParams>& ColorRegionGrowingParamTable() {
  using P = ColorRegionGrowingParams;
  static const ParamTable<P> table = {
      Row("alpha", &P::alpha, "", Closed(0, 1), "[Paper000] sec. 4.1",
          "Hybrid seed weight (0.7 was best)."),
      Row("neighbours", &P::neighbours, "points", Closed(3, 100), "ours",
          "k nearest within radius_m for normals, moments and growth ([Paper000]'s values are "
          "lost; as region_growing, and bounded as it)."),
      Row("radius_m", &P::radius_m, "m", OpenClosed(0, 0.05), "[Thesis] 4.1.3",
          "Neighbourhood radius r ([Paper000]'s value is lost); at most 5 cm as the other "
          "segmenters' normal support."),
      Row("colour_strict", &P::colour_strict, "", Closed(0, 2), "ours",
          "epsilon_1: the moment distance alone enough to join; 0 = this case off."),
      Row("angle_strict_deg", &P::angle_strict_deg, "deg", Closed(0, 90), "[Paper001] sec. 3.1",
          "theta_1: the normal angle alone enough to join (region_growing's smoothness); 0 = off."),
      Row("angle_loose_deg", &P::angle_loose_deg, "deg", Closed(0, 90), "ours",
          "theta_2 >> theta_1, joint with colour_loose; 0 = this case off."),
      Row("colour_loose", &P::colour_loose, "", Closed(0, 2), "ours",
          "epsilon_2 >> epsilon_1, joint with angle_loose_deg."),
      Row("min_segment_size", &P::min_segment_size, "points", AtLeast(1), "ours",
          "Smaller segments are dropped."),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status ColorRegionGrowingParams::Validate() const {
  return CheckParams(ColorRegionGrowingParamTable(), *this, "color_region_growing.");
}

PlaneSegmentation SegmentColorRegionGrowing(const Scan& scan,
                                            const ColorRegionGrowingParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "color_region_growing", true, r, clock)) return r;
  const std::vector<uint8_t> valid = segmenters::ValidMask(scan);
  const segmenters::Neighbours nb =
      segmenters::KNearest(scan, valid, params.neighbours - 1, params.radius_m, params.threads);
  clock.Mark(r, "neighbours");

  // 000 eq. (1)-(6) per point, over the point and its neighbours.
  const auto& pts = scan.points->points;
  std::vector<std::array<float, 3>> hsv(scan.size());
  for (size_t i = 0; i < scan.size(); ++i)
    if (valid[i]) hsv[i] = Hsv(scan.rgb[i]);
  std::vector<PointFeatures> f(scan.size());
  const float alpha = static_cast<float>(params.alpha);
  ParallelBlocks(scan.size(), params.threads, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) {
      if (!valid[i]) continue;
      const size_t m = nb.offset[i + 1] - nb.offset[i] + 1;
      const Eigen::Vector3d p = pts[i].getVector3fMap().cast<double>();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      std::array<double, 3> mu{};
      auto each = [&](auto&& fn) {
        fn(i);
        for (const uint32_t* j = nb.begin(i); j != nb.end(i); ++j) fn(*j);
      };
      each([&](size_t j) {
        mean += pts[j].getVector3fMap().cast<double>() - p;
        for (int c = 0; c < 3; ++c) mu[c] += hsv[j][c];
      });
      mean /= static_cast<double>(m);
      for (double& v : mu) v /= static_cast<double>(m);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      std::array<double, 3> m2{}, m3{};
      each([&](size_t j) {
        const Eigen::Vector3d d = pts[j].getVector3fMap().cast<double>() - p - mean;
        cov += d * d.transpose();
        for (int c = 0; c < 3; ++c) {
          const double dc = hsv[j][c] - mu[c];
          m2[c] += dc * dc;
          m3[c] += dc * dc * dc;
        }
      });
      PointFeatures& out = f[i];
      for (int c = 0; c < 3; ++c) {
        out.moments[c] = static_cast<float>(mu[c]);
        out.moments[3 + c] = static_cast<float>(std::sqrt(m2[c] / static_cast<double>(m)));
        out.moments[6 + c] = static_cast<float>(std::cbrt(m3[c] / static_cast<double>(m)));
      }
      if (m < 3) continue;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(cov / static_cast<double>(m));
      const Eigen::Vector3d ev = es.eigenvalues();
      if (!(ev.sum() > 0) || !(ev(1) > 0)) continue;
      Eigen::Vector3f n = es.eigenvectors().col(0).cast<float>().normalized();
      if (n.dot(ViewpointOf(scan, i) - pts[i].getVector3fMap()) < 0) n = -n;
      out.normal = n;
      out.curvature = static_cast<float>(std::max(0.0, ev(0)) / ev.sum());
      const float sigma = (out.moments[3] + out.moments[4] + out.moments[5]) / 3.0f;
      out.unstable = alpha * sigma + (1.0f - alpha) * out.curvature;  // eq. (6)
    }
  });
  clock.Mark(r, "features");

  auto colour_distance = [&](size_t a, size_t b) {
    float s = 0;
    for (int k = 0; k < 9; ++k) {
      const float d = f[a].moments[k] - f[b].moments[k];
      s += d * d;
    }
    return std::sqrt(s);
  };
  const float c1 = static_cast<float>(params.colour_strict);
  const float c2 = static_cast<float>(params.colour_loose);
  const float cos1 = params.angle_strict_deg > 0
                         ? static_cast<float>(std::cos(params.angle_strict_deg * M_PI / 180))
                         : 2.0f;
  const float cos2 = params.angle_loose_deg > 0
                         ? static_cast<float>(std::cos(params.angle_loose_deg * M_PI / 180))
                         : 2.0f;
  // eq. (7): connected and (colour strict or angle strict or (angle loose and colour loose)).
  auto similar = [&](size_t p, size_t q) {
    const float dc = colour_distance(p, q);
    if (c1 > 0 && dc < c1) return true;
    const float cosang = std::abs(f[p].normal.dot(f[q].normal));  // NaN: false below
    if (cosang > cos1) return true;
    return cosang > cos2 && dc < c2;
  };
  std::vector<std::pair<float, uint32_t>> order;
  for (size_t i = 0; i < scan.size(); ++i)
    if (valid[i] && std::isfinite(f[i].unstable)) order.emplace_back(f[i].unstable, i);
  std::sort(order.begin(), order.end());
  segmenters::GrowRegions(
      nb, order, similar, [](uint32_t) { return true; }, r.labels);
  clock.Mark(r, "grow");
  segmenters::Finish(scan, static_cast<size_t>(params.min_segment_size), r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry ColorRegionGrowingEntry() {
  SegmenterInfo info;
  info.name = "color_region_growing";
  info.number = 6;
  info.summary = "region growing with HSV colour moments + curvature seeds and hybrid criteria";
  info.source = "000 sec. 3.1-3.2 (colour-enhanced hybrid segmentation); written after the paper";
  info.needs_colour = true;
  info.input_note = "needs rgb; any scan (k nearest within radius_m)";
  return MakeEntry(info, ColorRegionGrowingParamTable(),
                   [](const Scan& s, const ColorRegionGrowingParams& p) {
                     return SegmentColorRegionGrowing(s, p);
                   });
}

}  // namespace segmenters
}  // namespace stevedore
