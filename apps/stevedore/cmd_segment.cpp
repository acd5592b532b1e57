// stevedore segment: run one plane segmenter on a scan, optionally score it against per-point
// ground-truth labels and write labels.bin, segments.json, a coloured PLY and a picture.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "sim/ground_truth.hpp"
#include "vision/io/png.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/pictures.hpp"
#include "vision/segmenters/metrics.hpp"
#include "vision/segmenters/registry.hpp"

namespace stevedore::cli {

namespace {

constexpr const char* kUsage =
    "usage: stevedore segment --method NAME SCAN [--param KEY=VALUE ...] [--gt LABELS]\n"
    "                         [--overlap T] [--min-truth N] [--out DIR]\n"
    "       stevedore segment --list\n"
    "Runs a plane segmenter (see --list for the methods, their parameters and defaults).\n"
    "  --gt LABELS   ground truth per point: a labels.bin (uint32 little-endian per point, scan\n"
    "                order; for an organised SCAN also one per valid cell, as `stevedore\n"
    "                simulate` writes them) or a .pcd/.ply whose `label` field is used (may be\n"
    "                SCAN itself);\n"
    "                label 0 = no truth. Prints point-wise accuracy (001), Hoover counts and the\n"
    "                noisy ratio (000) and Table II counts with R (003).\n"
    "  --overlap T   Hoover overlap threshold T in (0.5, 1] (default 0.8)\n"
    "  --min-truth N true segments with fewer points are not evaluated (default 0: all)\n"
    "  --out DIR     writes labels.bin (uint32 LE per input point, 0 = unlabelled),\n"
    "                segments.json, segments.ply (points coloured by segment), segments.png\n";

void PrintList() {
  for (const SegmenterInfo& m : ListSegmenters()) {
    std::printf("%d %s%s%s: %s\n", m.number, m.name.c_str(), m.needs_colour ? " [needs rgb]" : "",
                m.needs_organised ? " [organised only]" : "", m.summary.c_str());
    std::printf("  source: %s\n  input: %s\n", m.source.c_str(), m.input_note.c_str());
    for (const ParamListing& p : m.params)
      std::printf("    %-26s %-6s %-6s default %-8s range %-16s source %-20s %s\n", p.name.c_str(),
                  p.type.c_str(), p.unit.empty() ? "-" : p.unit.c_str(), p.default_value.c_str(),
                  p.range.c_str(), p.source.c_str(), p.description.c_str());
  }
}

Expected<std::vector<uint32_t>> ReadTruth(const std::string& path, const Scan& scan) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".pcd" || ext == ".ply") {
    auto truth_scan = ReadScan(path);
    if (!truth_scan) return truth_scan.status();
    if (!truth_scan->HasLabel()) return InvalidArgument(path + ": has no `label` field");
    if (truth_scan->size() != scan.size())
      return InvalidArgument(path + ": " + std::to_string(truth_scan->size()) +
                             " labels for a scan of " + std::to_string(scan.size()) + " points");
    return truth_scan->label;
  }
  auto labels = sim::ReadLabels(path, scan.size());
  if (labels || !scan.IsOrganised()) return labels;
  // `stevedore simulate` writes labels for the valid cells of its organised scan.ply only (the
  // order of scan_unorganised.ply): spread them back onto the grid.
  auto compact = sim::ReadLabels(path, scan.CountValid());
  if (!compact) return labels.status();
  std::vector<uint32_t> full(scan.size(), 0);
  for (size_t i = 0, k = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) full[i] = (*compact)[k++];
  return full;
}

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

std::string ToJson(const PlaneSegmentation& r,
                   const std::string& input,
                   const ParamOverrides& overrides,
                   size_t num_points) {
  nlohmann::json j;
  j["schema"] = "stevedore.plane_segmentation/v1";
  j["input"] = input;
  j["frame"] = "sensor";
  j["method"] = r.method;
  nlohmann::json params = nlohmann::json::object();
  for (const auto& [k, v] : overrides) params[k] = v;
  j["param_overrides"] = params;
  j["num_points"] = num_points;
  j["valid_points"] = r.valid_points;
  j["labelled_points"] = r.labelled_points;
  j["status"] = r.status.ok() ? "ok" : r.status.ToString();
  nlohmann::json segs = nlohmann::json::array();
  for (const PlaneSegment& s : r.segments) {
    nlohmann::json hull = nlohmann::json::array();
    for (const auto& h : s.hull) hull.push_back(Vec(h));
    segs.push_back(
        {{"label", s.label},
         {"normal", Vec(s.plane.normal)},
         {"d", s.plane.d},
         {"inliers", s.inliers},
         {"rmse_m", std::isfinite(s.rmse_m) ? nlohmann::json(s.rmse_m) : nlohmann::json()},
         {"class", SurfaceClassName(s.surface)},
         {"centroid", Vec(s.centroid)},
         {"hull", hull}});
  }
  j["segments"] = segs;
  nlohmann::json timing = nlohmann::json::object();
  for (const auto& t : r.timing_ms) timing[t.stage] = t.ms;
  j["timing_ms"] = timing;
  return j.dump(1);
}

/// Organised scans: the label grid. Unorganised: points projected onto their two main axes.
cv::Mat3b Picture(const Scan& scan, const std::vector<uint32_t>& labels) {
  if (scan.IsOrganised()) {
    cv::Mat3b img(scan.rows(), scan.cols(), cv::Vec3b(0, 0, 0));
    for (int r = 0; r < scan.rows(); ++r)
      for (int c = 0; c < scan.cols(); ++c) {
        const size_t i = static_cast<size_t>(r) * scan.cols() + c;
        if (scan.IsValid(i)) img(r, c) = LabelColour(labels[i]);
      }
    return img;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) mean += (*scan.points)[i].getVector3fMap().cast<double>(), ++n;
  if (n < 3) return cv::Mat3b(1, 1, cv::Vec3b(0, 0, 0));
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) {
      const Eigen::Vector3d d = (*scan.points)[i].getVector3fMap().cast<double>() - mean;
      cov += d * d.transpose();
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d a = es.eigenvectors().col(2), b = es.eigenvectors().col(1);
  double lo_a = INFINITY, hi_a = -INFINITY, lo_b = INFINITY, hi_b = -INFINITY;
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) {
      const Eigen::Vector3d d = (*scan.points)[i].getVector3fMap().cast<double>() - mean;
      lo_a = std::min(lo_a, d.dot(a)), hi_a = std::max(hi_a, d.dot(a));
      lo_b = std::min(lo_b, d.dot(b)), hi_b = std::max(hi_b, d.dot(b));
    }
  const double scale = 1200.0 / std::max(1e-9, std::max(hi_a - lo_a, hi_b - lo_b));
  const int w = std::max(1, static_cast<int>((hi_a - lo_a) * scale) + 1);
  const int h = std::max(1, static_cast<int>((hi_b - lo_b) * scale) + 1);
  cv::Mat3b img(h, w, cv::Vec3b(0, 0, 0));
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) {
      const Eigen::Vector3d d = (*scan.points)[i].getVector3fMap().cast<double>() - mean;
      const int x = static_cast<int>((d.dot(a) - lo_a) * scale);
      const int y = h - 1 - static_cast<int>((d.dot(b) - lo_b) * scale);
      img(std::clamp(y, 0, h - 1), std::clamp(x, 0, w - 1)) = LabelColour(labels[i]);
    }
  return img;
}

Status WriteOutputs(const std::string& dir,
                    const std::string& input,
                    const Scan& scan,
                    const PlaneSegmentation& r,
                    const ParamOverrides& overrides) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return NotFound(dir + ": cannot create directory: " + ec.message());
  if (Status s = sim::WriteLabels(r.labels, dir + "/labels.bin"); !s.ok()) return s;
  {
    std::ofstream out(dir + "/segments.json", std::ios::binary);
    out << ToJson(r, input, overrides, scan.size()) << "\n";
    if (!out) return DataLoss(dir + "/segments.json: cannot write");
  }
  PlyWriteOptions options;
  options.organised = false;
  if (Status s = WritePly(ColourByLabels(scan, r.labels), dir + "/segments.ply", options); !s.ok())
    return s;
  return WritePng(Picture(scan, r.labels), dir + "/segments.png");
}

void PrintMetrics(const SegmentationMetrics& m) {
  std::printf(
      "metrics over %zu points with truth (%d true, %d predicted segments):\n"
      "  001 point-wise accuracy %.4f (%d pairs)\n"
      "  000/Hoover T: correct %d, over %d (%d pieces), under %d (%d true), missed %d, noise %d; "
      "noisy ratio %.4f\n"
      "  003 Table II: surfaces %d, correct %d, over %d, under %d, missed %d, R %.1f %%\n",
      m.evaluated_points, m.truth_segments, m.predicted_segments, m.pointwise_accuracy, m.paired,
      m.hoover.correct, m.hoover.over, m.hoover.over_pieces, m.hoover.under, m.hoover.under_truth,
      m.hoover.missed, m.hoover.noise, m.noisy_ratio, m.table2.surfaces, m.table2.correct,
      m.table2.over, m.table2.under, m.table2.missed, 100.0 * m.table2.r);
}

}  // namespace

int RunSegment(int argc, char** argv) {
  const std::string cmd = "segment";
  Args args(argc, argv, {"help", "list"});
  if (Status s =
          args.CheckKnown({"help", "list", "method", "param", "gt", "out", "overlap", "min-truth"});
      !s.ok())
    return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  if (args.Has("list")) {
    PrintList();
    return kExitOk;
  }
  const auto method = args.Get("method");
  if (!method) return FailUsage(cmd, "--method NAME is required (see stevedore segment --list)");
  if (args.positionals().size() != 1) return FailUsage(cmd, "expects exactly one scan file");
  if (auto info = FindSegmenter(*method); !info) return Fail(cmd, info.status());
  ParamOverrides overrides;
  for (const std::string& kv : args.GetAll("param")) {
    auto parsed = ParseOverride(kv);
    if (!parsed) return Fail(cmd, parsed.status());
    overrides.push_back(*parsed);
  }
  if (Status s = CheckSegmenterParams(*method, overrides); !s.ok()) return Fail(cmd, s);
  SegmentationMetricsParams metric_params;
  auto overlap = args.GetDouble("overlap", metric_params.overlap_threshold);
  if (!overlap) return Fail(cmd, overlap.status());
  metric_params.overlap_threshold = *overlap;
  auto min_truth = args.GetInt("min-truth", 0);
  if (!min_truth) return Fail(cmd, min_truth.status());
  if (*min_truth < 0 || *min_truth > 1'000'000'000)
    return FailUsage(cmd, "--min-truth = " + std::to_string(*min_truth) + ", must be >= 0");
  metric_params.min_truth_points = static_cast<int>(*min_truth);
  if (Status s = metric_params.Validate(); !s.ok()) return Fail(cmd, s);

  if (auto dir = args.Get("out"))
    if (Status s = PrepareOutputDir("out", *dir); !s.ok()) return Fail(cmd, s);
  const std::string path = args.positionals()[0];
  auto scan = ReadScan(path);
  if (!scan) return Fail(cmd, scan.status());
  std::vector<uint32_t> truth;
  if (auto gt = args.Get("gt")) {
    auto t = ReadTruth(*gt, *scan);
    if (!t) return Fail(cmd, t.status());
    truth = std::move(*t);
  }
  const PlaneSegmentation r = RunSegmenter(*method, *scan, overrides);
  if (!r.status.ok()) return Fail(cmd, r.status);

  std::printf("%s on %s: %zu points, %zu valid, %zu labelled, %zu segments\n", method->c_str(),
              path.c_str(), scan->size(), r.valid_points, r.labelled_points, r.segments.size());
  std::printf(" label  points   normal x      y      z      d [m]   rmse [mm]  class\n");
  const size_t shown = std::min<size_t>(r.segments.size(), 30);
  for (size_t k = 0; k < shown; ++k) {
    const PlaneSegment& s = r.segments[k];
    std::printf("%6u %7zu   %6.3f %6.3f %6.3f %8.3f   %7.2f    %s\n", s.label, s.inliers,
                s.plane.normal.x(), s.plane.normal.y(), s.plane.normal.z(), s.plane.d,
                s.rmse_m * 1000, SurfaceClassName(s.surface));
  }
  if (shown < r.segments.size()) std::printf("  ... %zu more\n", r.segments.size() - shown);
  std::printf("timing [ms]:");
  for (const auto& t : r.timing_ms) std::printf(" %s %.1f", t.stage.c_str(), t.ms);
  std::printf("\n");
  if (!truth.empty()) {
    const SegmentationMetrics m = EvaluateSegmentation(r.labels, truth, metric_params);
    if (!m.status.ok()) return Fail(cmd, m.status);
    PrintMetrics(m);
  }
  if (auto dir = args.Get("out"))
    if (Status s = WriteOutputs(*dir, path, *scan, r, overrides); !s.ok()) return Fail(cmd, s);
  return kExitOk;
}

}  // namespace stevedore::cli
