#include "vision/segmenters/common.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "vision/normals/voxel_grid.hpp"

namespace stevedore {

const char* SurfaceClassName(SurfaceClass c) {
  switch (c) {
    case SurfaceClass::kUnclassified:
      return "unclassified";
    case SurfaceClass::kPlane:
      return "plane";
    case SurfaceClass::kCylinder:
      return "cylinder";
    case SurfaceClass::kComplex:
      return "complex";
  }
  return "unclassified";
}

double PlaneSegmentation::StageMs(const std::string& stage) const {
  for (const auto& t : timing_ms)
    if (t.stage == stage) return t.ms;
  return 0;
}

namespace segmenters {

std::vector<uint8_t> ValidMask(const Scan& scan) {
  std::vector<uint8_t> valid(scan.size());
  for (size_t i = 0; i < scan.size(); ++i) valid[i] = scan.IsValid(i) ? 1 : 0;
  return valid;
}

Status Begin(const Scan& scan, const std::string& method, bool needs_colour, PlaneSegmentation& r) {
  std::string name = method;  // `method` may alias r.method
  r = PlaneSegmentation{};
  r.method = std::move(name);
  if (Status s = scan.Validate(); !s.ok())
    return r.status = InvalidArgument(r.method + ": bad scan: " + s.message());
  if (scan.size() > std::numeric_limits<uint32_t>::max() - 1)
    return r.status = ResourceExhausted(r.method + ": more than 2^32 - 2 points");
  if (needs_colour && !scan.empty() && !scan.HasRgb())
    return r.status = FailedPrecondition(
               r.method +
               " needs colour (rgb per point) and this scan has none; use a geometric "
               "method (e.g. region_growing) or a coloured scan");
  r.labels.assign(scan.size(), 0);
  r.valid_points = scan.CountValid();
  return {};
}

bool FitSegmentPlane(const Scan& scan,
                     const std::vector<uint32_t>& indices,
                     Plane& plane,
                     double& rmse,
                     Eigen::Vector3d& centroid) {
  if (indices.size() < 3) return false;
  const auto& pts = scan.points->points;
  // Two passes (mean, then centred covariance) for precision far from the origin.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d view = Eigen::Vector3d::Zero();
  for (uint32_t i : indices) {
    mean += pts[i].getVector3fMap().cast<double>();
    view += ViewpointOf(scan, i).cast<double>();
  }
  mean /= static_cast<double>(indices.size());
  view /= static_cast<double>(indices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (uint32_t i : indices) {
    const Eigen::Vector3d d = pts[i].getVector3fMap().cast<double>() - mean;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(indices.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev(1) > 1e-14)) return false;
  plane.normal = es.eigenvectors().col(0).normalized();
  if (plane.normal.dot(view - mean) < 0) plane.normal = -plane.normal;
  plane.d = -plane.normal.dot(mean);
  rmse = std::sqrt(std::max(0.0, ev(0)));
  centroid = mean;
  return true;
}

std::vector<Eigen::Vector3d> ConvexHullOnPlane(const std::vector<Eigen::Vector3d>& points,
                                               const Plane& plane) {
  std::vector<Eigen::Vector3d> out;
  if (points.empty()) return out;
  const Eigen::Vector3d n = plane.normal.normalized();
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  const Eigen::Vector3d origin = -plane.d * n;
  std::vector<Eigen::Vector2d> q(points.size());
  for (size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d d = points[k] - origin;
    q[k] = {d.dot(u), d.dot(v)};
  }
  std::sort(q.begin(), q.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() < b.y();
  });
  q.erase(std::unique(q.begin(), q.end()), q.end());
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  // Andrew's monotone chain, counter-clockwise about the normal.
  std::vector<Eigen::Vector2d> h(2 * q.size());
  size_t k = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], q[i]) <= 0) --k;
    h[k++] = q[i];
  }
  for (size_t i = q.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], q[i]) <= 0) --k;
    h[k++] = q[i];
  }
  if (q.size() > 1) --k;  // the last point equals the first
  h.resize(std::max<size_t>(k, q.size() == 1 ? 1 : 0));
  for (const auto& p : h) out.push_back(origin + p.x() * u + p.y() * v);
  return out;
}

void Finish(const Scan& scan, size_t min_points, PlaneSegmentation& r) {
  uint32_t max_label = 0;
  for (uint32_t l : r.labels) max_label = std::max(max_label, l);
  std::vector<uint32_t> count(static_cast<size_t>(max_label) + 1, 0);
  for (uint32_t l : r.labels) ++count[l];
  std::vector<uint32_t> order;
  for (uint32_t l = 1; l <= max_label; ++l)
    if (count[l] > 0 && count[l] >= min_points) order.push_back(l);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return count[a] > count[b]; });
  std::vector<uint32_t> remap(count.size(), 0);
  for (size_t k = 0; k < order.size(); ++k) remap[order[k]] = static_cast<uint32_t>(k + 1);
  std::vector<std::vector<uint32_t>> members(order.size());
  for (size_t k = 0; k < order.size(); ++k) members[k].reserve(count[order[k]]);
  r.labelled_points = 0;
  for (size_t i = 0; i < r.labels.size(); ++i) {
    uint32_t& l = r.labels[i];
    l = remap[l];
    if (l > 0) {
      members[l - 1].push_back(static_cast<uint32_t>(i));
      ++r.labelled_points;
    }
  }
  r.segments.clear();
  r.segments.reserve(order.size());
  const auto& pts = scan.points->points;
  for (size_t k = 0; k < order.size(); ++k) {
    PlaneSegment s;
    s.label = static_cast<uint32_t>(k + 1);
    s.inliers = members[k].size();
    double rmse = 0;
    if (FitSegmentPlane(scan, members[k], s.plane, rmse, s.centroid)) {
      s.rmse_m = rmse;
      std::vector<Eigen::Vector3d> p3;
      p3.reserve(members[k].size());
      for (uint32_t i : members[k]) p3.push_back(pts[i].getVector3fMap().cast<double>());
      s.hull = ConvexHullOnPlane(p3, s.plane);
    } else {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (uint32_t i : members[k]) c += pts[i].getVector3fMap().cast<double>();
      s.centroid = c / static_cast<double>(std::max<size_t>(1, members[k].size()));
    }
    r.segments.push_back(std::move(s));
  }
  r.status = Status::Ok();
}

Neighbours GridNeighbours(const Scan& scan,
                          const std::vector<uint8_t>& valid,
                          bool four,
                          double max_distance) {
  Neighbours nb;
  const int rows = scan.rows(), cols = scan.cols();
  const size_t n = scan.size();
  nb.offset.assign(n + 1, 0);
  nb.index.reserve(n * (four ? 4 : 8));
  const float max2 = max_distance > 0 ? static_cast<float>(max_distance * max_distance)
                                      : std::numeric_limits<float>::infinity();
  const auto& pts = scan.points->points;
  static constexpr int kDr[8] = {-1, 0, 0, 1, -1, -1, 1, 1};
  static constexpr int kDc[8] = {0, -1, 1, 0, -1, 1, -1, 1};
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r) * cols + c;
      if (valid[i]) {
        for (int k = 0; k < (four ? 4 : 8); ++k) {
          const int rr = r + kDr[k], cc = c + kDc[k];
          if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
          const size_t j = static_cast<size_t>(rr) * cols + cc;
          if (!valid[j]) continue;
          if ((pts[j].getVector3fMap() - pts[i].getVector3fMap()).squaredNorm() > max2) continue;
          nb.index.push_back(static_cast<uint32_t>(j));
        }
      }
      nb.offset[i + 1] = static_cast<uint32_t>(nb.index.size());
    }
  }
  return nb;
}

void MajorityFill(const Scan& scan,
                  const std::vector<uint8_t>& valid,
                  double radius,
                  std::vector<uint32_t>& labels) {
  const double cell = radius / 2;
  const auto& pts = scan.points->points;
  const VoxelGrid grid{cell};
  // Label histograms per voxel, CSR over voxels sorted by key.
  struct Item {
    uint64_t key;
    uint32_t label;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < labels.size(); ++i)
    if (valid[i] && labels[i] > 0)
      items.push_back({grid.KeyOf(pts[i].x, pts[i].y, pts[i].z), labels[i]});
  if (items.empty()) return;
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.key != b.key ? a.key < b.key : a.label < b.label;
  });
  struct Bin {
    uint32_t label, count;
  };
  std::vector<uint64_t> keys;
  std::vector<uint32_t> first;
  std::vector<Bin> bins;
  for (size_t k = 0; k < items.size(); ++k) {
    if (k == 0 || items[k].key != items[k - 1].key) {
      keys.push_back(items[k].key);
      first.push_back(static_cast<uint32_t>(bins.size()));
    }
    if (k > 0 && items[k].key == items[k - 1].key && items[k].label == items[k - 1].label)
      ++bins.back().count;
    else
      bins.push_back({items[k].label, 1});
  }
  first.push_back(static_cast<uint32_t>(bins.size()));
  const std::vector<uint32_t> input = labels;
  const double r2 = radius * radius;
  std::vector<std::pair<uint32_t, uint32_t>> tally;
  for (size_t i = 0; i < input.size(); ++i) {
    if (!valid[i] || input[i] > 0) continue;
    const int64_t cx = grid.Coord(pts[i].x), cy = grid.Coord(pts[i].y), cz = grid.Coord(pts[i].z);
    tally.clear();
    for (int64_t dx = -2; dx <= 2; ++dx)
      for (int64_t dy = -2; dy <= 2; ++dy)
        for (int64_t dz = -2; dz <= 2; ++dz) {
          const double ex = (cx + dx + 0.5) * cell - pts[i].x;
          const double ey = (cy + dy + 0.5) * cell - pts[i].y;
          const double ez = (cz + dz + 0.5) * cell - pts[i].z;
          if (ex * ex + ey * ey + ez * ez > r2) continue;
          const uint64_t key = VoxelGrid::Key(cx + dx, cy + dy, cz + dz);
          auto it = std::lower_bound(keys.begin(), keys.end(), key);
          if (it == keys.end() || *it != key) continue;
          const size_t v = static_cast<size_t>(it - keys.begin());
          for (uint32_t b = first[v]; b < first[v + 1]; ++b) {
            auto t = std::find_if(tally.begin(), tally.end(),
                                  [&](const auto& e) { return e.first == bins[b].label; });
            if (t == tally.end())
              tally.emplace_back(bins[b].label, bins[b].count);
            else
              t->second += bins[b].count;
          }
        }
    uint32_t best = 0, best_count = 0;
    for (const auto& [l, c] : tally)
      if (c > best_count || (c == best_count && l < best)) best = l, best_count = c;
    labels[i] = best;
  }
}

Normals SegmenterNormals(const Scan& scan, double radius_m, int threads) {
  NormalParams np;
  np.radius_m = radius_m;
  np.threads = threads;
  return EstimateNormals(scan, np);
}

}  // namespace segmenters
}  // namespace stevedore
