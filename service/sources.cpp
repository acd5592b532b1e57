#include "service/sources.hpp"

#include <algorithm>
#include <filesystem>

#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore::service {
namespace {

class SimulatorSource final : public ScanSource {
 public:
  SimulatorSource(sim::ScenePreset preset, uint64_t seed) : preset_(std::move(preset)), seed_(seed) {}
  Expected<Scan> Acquire(int /*timeout_s*/) override {
    const uint64_t seed = seed_++;
    const sim::Scene scene = sim::BuildScene(preset_, seed);
    auto result = sim::Simulate(scene, sim::ParamsForPreset(preset_), seed);
    if (!result.ok()) return result.status();
    return std::move(result.value().scan);
  }
  std::string Name() const override { return "simulator:" + preset_.name; }

 private:
  sim::ScenePreset preset_;
  uint64_t seed_;
};

class ReplaySource final : public ScanSource {
 public:
  ReplaySource(std::string dir, std::vector<std::string> files)
      : dir_(std::move(dir)), files_(std::move(files)) {}
  Expected<Scan> Acquire(int /*timeout_s*/) override {
    const std::string& path = files_[next_++ % files_.size()];
    return ReadScan(path);
  }
  std::string Name() const override { return "replay:" + dir_; }

 private:
  std::string dir_;
  std::vector<std::string> files_;
  size_t next_ = 0;
};

}  // namespace

Expected<std::unique_ptr<ScanSource>> MakeSource(const SourceConfig& config) {
  if (Status s = config.Validate(); !s.ok()) return s;
  const size_t colon = config.spec.find(':');
  const std::string kind = config.spec.substr(0, colon);
  const std::string arg = config.spec.substr(colon + 1);
  if (kind == "simulator") {
    auto preset = arg == "default" ? Expected<sim::ScenePreset>(sim::DefaultPreset())
                                   : sim::FindPreset(arg);
    if (!preset.ok()) return NotFound("source.spec = '" + config.spec + "': " + preset.status().message());
    return std::unique_ptr<ScanSource>(new SimulatorSource(preset.value(), config.seed));
  }
  if (kind == "replay") {
    std::error_code ec;
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(arg, ec)) {
      const std::string ext = e.path().extension().string();
      if (e.is_regular_file() && (ext == ".ply" || ext == ".pcd")) files.push_back(e.path().string());
    }
    if (ec) return NotFound("source.spec = '" + config.spec + "': " + ec.message());
    if (files.empty()) {
      return NotFound("source.spec = '" + config.spec + "': no .ply or .pcd scans in " + arg);
    }
    std::sort(files.begin(), files.end());
    return std::unique_ptr<ScanSource>(new ReplaySource(arg, std::move(files)));
  }
  return FailedPrecondition("source.spec = '" + config.spec +
                            "': the live LMS4000 source is not wired into stevedored yet");
}

}  // namespace stevedore::service
