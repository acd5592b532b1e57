#include "replay/replay.hpp"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "plc/detection_result.hpp"
#include "record/detect_yaml.hpp"
#include "replay/detect_output.hpp"
#include "sim/ground_truth.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore::replay {

namespace fs = std::filesystem;

namespace {

bool HasExtension(const fs::path& p, std::initializer_list<const char*> exts) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return std::any_of(exts.begin(), exts.end(), [&](const char* x) { return e == x; });
}

std::string Sanitise(std::string s) {
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_')) c = '_';
  return s.empty() ? "scan" : s;
}

}  // namespace

Expected<std::vector<Input>> CollectInputs(const std::vector<std::string>& paths,
                                           const fs::path& out_dir) {
  std::vector<Input> items;
  std::error_code ec;
  const fs::path out_abs = fs::weakly_canonical(out_dir, ec);
  for (const std::string& arg : paths) {
    const fs::path p(arg);
    if (fs::is_regular_file(p, ec)) {
      if (HasExtension(p, {".stvrec"}))
        items.push_back({arg, Sanitise(p.stem().string()), true});
      else if (HasExtension(p, {".ply", ".pcd"}))
        items.push_back({arg, Sanitise(p.stem().string()), false});
      else
        return InvalidArgument(arg + ": not a recording (.stvrec) or a PLY/PCD scan");
      continue;
    }
    if (!fs::is_directory(p, ec)) return NotFound(arg + ": no such file or directory");
    std::vector<Input> found;
    for (auto it = fs::recursive_directory_iterator(p, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
      const fs::path f = it->path();
      if (it->is_directory() && fs::weakly_canonical(f, ec) == out_abs) {
        it.disable_recursion_pending();  // our own output
        continue;
      }
      if (!it->is_regular_file() || f.filename().string().front() == '.') continue;
      const bool sim_dir = fs::exists(f.parent_path() / "ground_truth.json");
      const bool rec = HasExtension(f, {".stvrec"});
      const bool scan =
          HasExtension(f, {".ply", ".pcd"}) && (!sim_dir || f.filename() == "scan.ply");
      if (!rec && !scan) continue;
      fs::path rel = fs::relative(f, p, ec);
      std::string name = (sim_dir && scan) ? rel.parent_path().string()
                                           : (rel.parent_path() / rel.stem()).string();
      if (name.empty() || name == ".")
        name = (sim_dir && scan) ? p.filename().string() : f.stem().string();
      found.push_back({f.string(), Sanitise(name), rec});
    }
    if (ec) return NotFound(arg + ": cannot list: " + ec.message());
    std::sort(found.begin(), found.end(),
              [](const Input& a, const Input& b) { return a.path < b.path; });
    items.insert(items.end(), found.begin(), found.end());
  }
  std::map<std::string, int> seen;
  for (Input& it : items)
    if (int n = seen[it.name]++; n > 0) it.name += "-" + std::to_string(n + 1);
  if (items.empty()) return InvalidArgument("no recordings or scans found in the given paths");
  return items;
}

Expected<DetectParams> ParamsFor(const ReplayOptions& opt, const record::CycleRecord* rec) {
  // A recording stores every parameter: they start from the code's defaults, not --params.
  const bool stored = rec && !rec->detect_params.empty();
  DetectParams p = opt.base;
  if (stored) {
    auto sp = record::StoredParams(*rec);
    if (!sp) return sp.status();
    p = std::move(*sp);
  }
  if (opt.config)
    if (Status s = record::ApplyCellYamlFile(*opt.config, p); !s.ok()) return s;
  if (Status s = ApplyDetectOverrides(p, opt.sets); !s.ok()) return s;
  // Results do not depend on the thread count (vision/normals/normals.hpp).
  p.normals.threads = opt.threads_per_job;
  return p;
}

Status ReplayScan(const Input& item, const ReplayOptions& opt, ScanResult& row) {
  const auto t0 = std::chrono::steady_clock::now();
  Scan scan;
  DetectParams params;
  std::optional<record::CycleRecord> rec;
  std::optional<sim::GroundTruth> truth;
  if (item.recording) {
    auto r = record::ReadRecording(item.path);
    if (!r) return r.status();
    rec = std::move(*r);
    auto s = record::ScanOf(*rec);
    if (!s) return Status(s.status().code(), item.path + ": " + s.status().message());
    scan = std::move(*s);
    if (!rec->ground_truth_json.empty()) {
      auto t = sim::GroundTruthFromJson(rec->ground_truth_json, item.path + " (ground truth)");
      if (!t) return t.status();
      truth = std::move(*t);
    }
    row.source = "recording";
  } else {
    auto s = ReadScan(item.path);
    if (!s) return s.status();
    scan = std::move(*s);
    const fs::path gt = fs::path(item.path).parent_path() / "ground_truth.json";
    if (fs::exists(gt)) {
      std::ifstream in(gt, std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      auto t = sim::GroundTruthFromJson(text.str(), gt.string());
      if (!t) return t.status();
      truth = std::move(*t);
    }
    row.source = HasExtension(item.path, {".pcd"}) ? "pcd" : "ply";
  }
  auto p = ParamsFor(opt, rec ? &*rec : nullptr);
  if (!p) return Status(p.status().code(), item.path + ": " + p.status().message());
  params = *p;

  const Detection det = DetectBoxes(scan, params);
  if (!det.status.ok() && det.status.code() != StatusCode::kFailedPrecondition)
    return Status(det.status.code(), item.path + ": " + det.status.message());
  row.points = scan.size();
  row.valid = scan.CountValid();
  row.status = det.status.ok() ? "ok" : det.status.ToString();
  row.boxes = static_cast<int>(det.boxes.size());
  row.rejected = static_cast<int>(det.rejected.size());
  row.timing_ms = det.timing_ms;
  if (opt.plc_frame) {
    row.plc = plc::PlcResultOf(det, *opt.plc_frame);
    row.plc.processing_ms = det.timing_ms.count("total") ? det.timing_ms.at("total") : 0.0;
  }

  const fs::path dir = opt.out / "scans" / item.name;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return NotFound(dir.string() + ": cannot create directory: " + ec.message());
  {
    const std::string json_path = (dir / "result.json").string();
    std::ofstream out(json_path, std::ios::binary);
    out << DetectionToJson(det, item.path, scan.size());
    if (!out) return DataLoss(json_path + ": cannot write");
  }
  if (opt.pictures) {
    if (Status s = WriteDebug(scan, det, dir.string(), item.path); !s.ok()) return s;
    if (fs::exists(dir / "boxes.png")) row.pictures.push_back("boxes.png");
  }
  if (truth) {
    row.has_truth = true;
    const Eigen::Isometry3d T =
        det.status.ok() ? det.frame.T_sensor_pile : Eigen::Isometry3d::Identity();
    row.eval = EvaluateBoxes(Faces(det), sim::ReferencesFromTruth(*truth), T);
  }
  if (opt.compare == CompareMode::kStored) {
    if (rec && rec->has_result) {
      row.compare = Compare(PosesOf(rec->result), PosesOf(det), opt.tol);
    } else {
      row.compare = CompareResult{};
      row.compare->baseline_note = rec ? "no stored result" : "not a recording";
      row.compare->exceeded = true;
    }
  } else if (opt.compare == CompareMode::kDir) {
    const fs::path prev = opt.compare_dir / "scans" / item.name / "result.json";
    auto before = PosesOfJson(prev.string());
    if (before) {
      row.compare = Compare(*before, PosesOf(det), opt.tol);
    } else if (before.status().code() == StatusCode::kNotFound) {
      row.compare = CompareResult{};
      row.compare->baseline_note = "not in " + opt.compare_dir.string();
      row.compare->exceeded = true;
    } else {
      return before.status();
    }
  }
  row.wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  row.done = true;
  return {};
}

Expected<std::vector<ScanResult>> ReplayAll(
    const std::vector<Input>& inputs,
    const ReplayOptions& opt,
    const std::function<void(size_t done, const std::string& name)>& on_done) {
  std::vector<ScanResult> rows(inputs.size());
  std::atomic<size_t> next{0};
  std::mutex mu;
  size_t done = 0;
  Status first_error;
  auto worker = [&] {
    while (true) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!first_error.ok()) return;
      }
      const size_t i = next++;
      if (i >= inputs.size()) return;
      Status s = ReplayScan(inputs[i], opt, rows[i]);
      std::lock_guard<std::mutex> lock(mu);
      if (!s.ok()) {
        if (first_error.ok()) first_error = s;
        return;
      }
      if (on_done) on_done(++done, inputs[i].name);
    }
  };
  std::vector<std::thread> threads;
  const int n = std::min<int>(opt.jobs, static_cast<int>(inputs.size()));
  for (int k = 0; k < n; ++k) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (!first_error.ok()) return first_error;
  return rows;
}

}  // namespace stevedore::replay
