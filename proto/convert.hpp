#pragma once
// Conversions between the C++ types of vision/ and the wire messages of proto/stevedore/v1.
// Inbound conversions check everything a client can get wrong and name the field in the
// status; outbound ones cannot fail.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "stevedore/v1/detection.pb.h"
#include "stevedore/v1/scan.pb.h"
#include "stevedore/v1/service.pb.h"
#include "vision/detect/detect.hpp"
#include "vision/scan.hpp"

namespace stevedore::wire {

/// Points a scan may have before a message or upload is refused with RESOURCE_EXHAUSTED; the
/// service sets it from its configuration.
struct ScanLimits {
  size_t max_points = 4'000'000;  ///< an LMS4000 sweep is 0.75-1.1 M points
};

/// A scan from its message. INVALID_ARGUMENT naming `field` (e.g. "scan.xyz_m") for arrays of
/// the wrong length or bad status bytes, RESOURCE_EXHAUSTED beyond the limit. Non-finite
/// coordinates become an invalid cell (NaN x y z, status kInvalid), as the scan model demands.
Expected<Scan> ScanFromProto(const v1::Scan& msg,
                             const ScanLimits& limits = {},
                             const std::string& field = "scan");
void ScanToProto(const Scan& scan, v1::Scan* msg);

/// The chunks of an upload: a header, then at most `points_per_chunk` points each.
std::vector<v1::ScanChunk> ScanToChunks(const Scan& scan, size_t points_per_chunk = 65536);

/// Reassembles a chunked upload, checking each chunk as it arrives so a bad stream is refused
/// at its first bad chunk.
class ScanAssembler {
 public:
  explicit ScanAssembler(ScanLimits limits = {}) : limits_(limits) {}
  /// Chunk k (0-based) of the stream.
  Status Add(const v1::ScanChunk& chunk);
  /// INVALID_ARGUMENT if fewer points than the header announced have arrived.
  Expected<Scan> Finish();
  size_t points_received() const { return received_; }
  size_t points_expected() const { return expected_; }

 private:
  void GrowTo(size_t points);
  ScanLimits limits_;
  bool have_header_ = false;
  size_t chunks_ = 0;
  size_t expected_ = 0;
  size_t received_ = 0;
  v1::ScanChunk::Header header_;
  Scan scan_;
};

/// Options of a result message.
struct ResultOptions {
  bool include_point_labels = false;
  std::string euler_convention = "zyx_kuka_abc";  ///< for PickTarget.euler_deg
};

/// Fills the result message from a detection of `scan` (identity fields such as result_id,
/// sequence and source are the caller's).
void DetectionToProto(const Detection& detection,
                      const Scan& scan,
                      const ResultOptions& options,
                      v1::DetectResult* msg);

/// "name=value" strings for ApplyDetectOverrides / segmenter overrides.
std::vector<std::string> Assignments(
    const google::protobuf::RepeatedPtrField<v1::ParameterValue>& values);

}  // namespace stevedore::wire
