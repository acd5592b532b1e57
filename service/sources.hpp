#pragma once
// Where Trigger gets its scans (SourceConfig::spec): the simulator, a directory of recorded
// scans, or a live LMS4000.

#include <map>
#include <memory>
#include <string>

#include "core/status.hpp"
#include "service/config.hpp"
#include "stevedore/v1/detection.pb.h"
#include "stevedore/v1/recording.pb.h"
#include "vision/scan.hpp"

namespace stevedore::service {

class ScanSource {
 public:
  virtual ~ScanSource() = default;
  /// The next scan. Called from one worker at a time (the engine serialises calls).
  /// Healthy(), Counters() and LastError() may be called from any thread meanwhile.
  /// UNAVAILABLE at once when the sensor is known to be down (not after `timeout_s`),
  /// DEADLINE_EXCEEDED when it streams but no scan completed in time.
  virtual Expected<Scan> Acquire(int timeout_s) = 0;
  /// "simulator:default", "replay:/data/scans", "lms4000:192.168.0.1:2112"
  virtual std::string Name() const = 0;
  /// False when the sensor is known to be unreachable or delivers no scans (reported to the
  /// PLC, and as NOT_SERVING of "stevedore.v1.Stevedore" in gRPC health).
  virtual bool Healthy() const { return true; }
  /// Counters for monitoring (GetStatus): the live sensor's driver health, sweeps completed
  /// and failed, the profile rate of the last sweep. Empty for sources without any.
  virtual std::map<std::string, double> Counters() const { return {}; }
  /// The most recent acquisition problem, "" if none.
  virtual std::string LastError() const { return ""; }
  /// The raw device telegrams of the scan the last Acquire returned (live sensors), for the
  /// recorder; null for sources without any. Called right after Acquire, same thread.
  virtual std::shared_ptr<const v1::RawTelegrams> TakeRaw() { return nullptr; }
  /// How complete the scan the last Acquire returned is (lost profiles, gaps); `measured`
  /// false when the source cannot tell. Called right after Acquire, same thread.
  virtual v1::ScanCompleteness TakeCompleteness() { return {}; }
};

/// The source of a spec; INVALID_ARGUMENT/NOT_FOUND naming source.spec when it cannot work
/// (unknown scene, empty directory). `keep_raw`: a live sensor keeps each sweep's raw
/// telegrams for TakeRaw (only worth it when something records them: 600 re-serialised
/// telegrams a second otherwise thrown away).
Expected<std::unique_ptr<ScanSource>> MakeSource(const SourceConfig& config, bool keep_raw = false);

}  // namespace stevedore::service
