#include "vision/segmenters/graph_segmentation.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

struct Edge {
  uint32_t a, b;
  float w_norm;
};

/// 004 sec. III: the normal of q0 is the smallest principal component of its (up to 8) mesh
/// neighbours q1..qm, centred on their own mean (PlanePCA).
std::vector<Eigen::Vector3f> MeshNormals(const Scan& scan, const segmenters::Neighbours& mesh) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3f> out(scan.size(), Eigen::Vector3f(nan, nan, nan));
  const auto& pts = scan.points->points;
  for (size_t i = 0; i < scan.size(); ++i) {
    const size_t m = mesh.offset[i + 1] - mesh.offset[i];
    if (m < 3) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const uint32_t* j = mesh.begin(i); j != mesh.end(i); ++j)
      mean += pts[*j].getVector3fMap().cast<double>();
    mean /= static_cast<double>(m);
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    for (const uint32_t* j = mesh.begin(i); j != mesh.end(i); ++j) {
      const Eigen::Vector3d d = pts[*j].getVector3fMap().cast<double>() - mean;
      c += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(c);
    if (!(es.eigenvalues()(1) > 1e-16)) continue;
    Eigen::Vector3f n = es.eigenvectors().col(0).cast<float>().normalized();
    if (n.dot(ViewpointOf(scan, i) - pts[i].getVector3fMap()) < 0) n = -n;
    out[i] = n;
  }
  return out;
}

}  // namespace

const ParamTable<GraphSegmentationParams>& GraphSegmentationParamTable() {
  using P = GraphSegmentationParams;
  static const ParamTable<P> table = {
      Row("edge_cut_m", &P::edge_cut_m, "m", OpenClosed(0, 10), "[Paper004] Table 1",
          "Mesh edges longer than this are cut."),
      Row("k_rgb", &P::k_rgb, "RGB x points", Positive(), "[Paper004] Table 1",
          "Colour scale constant (fig. 4e: 9000)."),
      Row("k_norm", &P::k_norm, "rad x points", Positive(), "[Paper004] Table 1",
          "Normal scale constant."),
      Row("min_size", &P::min_size, "points", AtLeast(1), "[Paper004] Table 1",
          "Smallest segment."),
      Row("normal_radius_m", &P::normal_radius_m, "m", Closed(0, 0.05), "[Thesis] 4.1.3",
          "Normal support; 0 = [Paper004]'s PlanePCA over the 8 mesh neighbours (noisy at full "
          "LMS4000 density); at most 5 cm as the other segmenters' normal support."),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status GraphSegmentationParams::Validate() const {
  return CheckParams(GraphSegmentationParamTable(), *this, "graph_segmentation.");
}

PlaneSegmentation SegmentGraph(const Scan& scan, const GraphSegmentationParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "graph_segmentation", true, r, clock)) return r;
  const std::vector<uint8_t> valid = segmenters::ValidMask(scan);
  const segmenters::Neighbours mesh =
      scan.IsOrganised() ? segmenters::GridNeighbours(scan, valid, false, params.edge_cut_m)
                         : segmenters::KNearest(scan, valid, 8, params.edge_cut_m, params.threads);
  clock.Mark(r, "mesh");
  std::vector<Eigen::Vector3f> normals;
  if (params.normal_radius_m > 0) {
    auto est = segmenters::SegmenterNormals(scan, params.normal_radius_m, params.threads);
    if (!est.status.ok()) {
      r.status = est.status;
      return r;
    }
    normals = std::move(est.normal);
  } else {
    normals = MeshNormals(scan, mesh);
  }
  clock.Mark(r, "normals");

  // Undirected edges, each once, bucketed by the integer squared RGB distance.
  constexpr uint32_t kBuckets = 3 * 255 * 255 + 1;
  std::vector<uint32_t> bucket_count(kBuckets + 1, 0);
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  pairs.reserve(mesh.index.size());
  for (size_t i = 0; i < mesh.size(); ++i)
    for (const uint32_t* j = mesh.begin(i); j != mesh.end(i); ++j) {
      if (*j > i)
        pairs.emplace_back(static_cast<uint32_t>(i), *j);
      else if (!scan.IsOrganised())  // k-NN is not symmetric: keep j -> i too, dedupe below
        pairs.emplace_back(*j, static_cast<uint32_t>(i));
    }
  if (!scan.IsOrganised()) {
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  }
  auto rgb2 = [&](uint32_t a, uint32_t b) {
    const Rgb& u = scan.rgb[a];
    const Rgb& v = scan.rgb[b];
    const int dr = u.r - v.r, dg = u.g - v.g, db = u.b - v.b;  // eq. (4), with b for its 2nd g
    return static_cast<uint32_t>(dr * dr + dg * dg + db * db);
  };
  for (const auto& [a, b] : pairs) ++bucket_count[rgb2(a, b) + 1];
  for (uint32_t k = 1; k <= kBuckets; ++k) bucket_count[k] += bucket_count[k - 1];
  std::vector<Edge> edges(pairs.size());
  std::vector<float> w_rgb(pairs.size());
  {
    std::vector<uint32_t> fill(bucket_count.begin(), bucket_count.end() - 1);
    for (const auto& [a, b] : pairs) {
      const uint32_t w2 = rgb2(a, b);
      const uint32_t slot = fill[w2]++;
      const float dot = normals[a].dot(normals[b]);
      const float w_norm =
          std::isfinite(dot) ? std::acos(std::clamp(dot, -1.0f, 1.0f)) : static_cast<float>(M_PI);
      edges[slot] = {a, b, w_norm};
      w_rgb[slot] = std::sqrt(static_cast<float>(w2));
    }
  }
  clock.Mark(r, "weights_sort");

  segmenters::UnionFind uf(scan.size());
  std::vector<float> int_rgb(scan.size(), 0.0f), int_norm(scan.size(), 0.0f);
  const float k_rgb = static_cast<float>(params.k_rgb), k_norm = static_cast<float>(params.k_norm);
  for (size_t e = 0; e < edges.size(); ++e) {
    const uint32_t ra = uf.Find(edges[e].a), rb = uf.Find(edges[e].b);
    if (ra == rb) continue;
    const float na = static_cast<float>(uf.Size(ra)), nbs = static_cast<float>(uf.Size(rb));
    const float wr = w_rgb[e], wn = edges[e].w_norm;
    if (!(wr < int_rgb[ra] + k_rgb / na && wr < int_rgb[rb] + k_rgb / nbs)) continue;
    if (!(wn < int_norm[ra] + k_norm / na && wn < int_norm[rb] + k_norm / nbs)) continue;
    const float in = std::max({int_norm[ra], int_norm[rb], wn});
    const uint32_t root = uf.Union(ra, rb);
    int_rgb[root] = wr;
    int_norm[root] = in;
  }
  clock.Mark(r, "merge");
  const uint32_t min_size = static_cast<uint32_t>(params.min_size);
  for (const Edge& e : edges) {
    const uint32_t ra = uf.Find(e.a), rb = uf.Find(e.b);
    if (ra != rb && (uf.Size(ra) < min_size || uf.Size(rb) < min_size)) uf.Union(ra, rb);
  }
  std::vector<uint32_t> root_label(scan.size(), 0);
  uint32_t next = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!valid[i]) continue;
    const uint32_t root = uf.Find(static_cast<uint32_t>(i));
    if (root_label[root] == 0) root_label[root] = ++next;
    r.labels[i] = root_label[root];
  }
  clock.Mark(r, "min_size");
  segmenters::Finish(scan, min_size, r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry GraphSegmentationEntry() {
  SegmenterInfo info;
  info.name = "graph_segmentation";
  info.number = 7;
  info.summary = "Felzenszwalb-style graph segmentation on the scan mesh, colour + normal weights";
  info.source = "004 (Strom, Richardson, Olson 2010), Table 1 defaults";
  info.needs_colour = true;
  info.uses_organised = true;
  info.input_note =
      "needs rgb; organised scans use the grid mesh, unorganised ones 8 nearest neighbours";
  return MakeEntry(
      info, GraphSegmentationParamTable(),
      [](const Scan& s, const GraphSegmentationParams& p) { return SegmentGraph(s, p); });
}

}  // namespace segmenters
}  // namespace stevedore
