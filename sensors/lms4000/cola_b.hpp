#pragma once
// CoLa-B ("Command Language binary") framing as spoken by SICK LMS4000 / TiM / LMS1xx lidars on
// TCP port 2112.
//
// A frame is  02 02 02 02 | uint32 BE payload length | payload | uint8 XOR of the payload bytes.
// (SICK LMS4000 operating instructions, annex 12; SICKAG/sick_scan_xd
// SickScanCommon::setLengthAndCRCinBinarySopasRequest and SopasBase::findFrameInReceiveBuffer.)
// The payload starts with the 3-letter command type ("sMN", "sSN", ...), a space and the command
// name; arguments, if any, follow after one more space in big-endian binary.
//
// ColaBFramer is the receive side: it takes TCP bytes in arbitrary chunks and yields complete,
// checksum-verified payloads. It never throws, never allocates more than
// max_payload_bytes + 9 bytes of buffer per frame and recovers from any byte sequence by searching
// for the next magic.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"

namespace stevedore::sensors::lms4000 {

inline constexpr std::array<uint8_t, 4> kColaBMagic = {0x02, 0x02, 0x02, 0x02};
inline constexpr size_t kColaBHeaderBytes = 8;    ///< magic + length
inline constexpr size_t kColaBOverheadBytes = 9;  ///< magic + length + checksum

struct ColaBFramerParams {
  /// Largest payload accepted [bytes]; a frame declaring more is counted in `oversized` and the
  /// framer resynchronises on the next magic. 1 MiB is far above any LMDscandata telegram
  /// (LMS4000, 841 points DIST+RSSI: ~3.5 kB; MRS6000: ~30 kB) and bounds memory per connection.
  /// Valid range: >= 1.
  size_t max_payload_bytes = size_t{1} << 20;

  Status Validate() const;
};

/// Counters of everything the framer saw. All start at 0 and only grow (Reset() clears them).
struct ColaBFramerStats {
  uint64_t frames = 0;         ///< frames with a valid checksum handed out
  uint64_t bad_checksums = 0;  ///< complete frames whose XOR did not match (dropped)
  uint64_t oversized = 0;      ///< frames declaring a payload > max_payload_bytes (dropped)
  uint64_t resyncs = 0;        ///< times the framer had to search for the next magic
  uint64_t garbage_bytes = 0;  ///< bytes discarded outside of valid frames
  uint64_t discarded_partial_bytes = 0;  ///< bytes of unfinished frames dropped at Discontinuity()
  uint64_t bytes_fed = 0;                ///< all bytes passed to Feed()
};

/// One received frame.
struct ColaBFrame {
  uint64_t stream_offset = 0;    ///< offset of the frame's first magic byte in the fed byte stream
  std::vector<uint8_t> payload;  ///< without magic, length and checksum
  /// Frames dropped for a bad checksum between the previous frame handed out and this one, so
  /// that a reader can tell in stream order where telegrams were lost.
  uint64_t bad_checksums_before = 0;
};

/// Streaming CoLa-B deframer (state lives across reads, hence a class).
///
/// Recovery rules:
///  * bytes before a magic are garbage (counted, dropped);
///  * a declared length > max_payload_bytes: `oversized`, skip one byte, search the next magic;
///  * a bad checksum: `bad_checksums`, skip one byte, search the next magic. Skipping only one
///    byte (not the whole declared frame) recovers the frames that follow a frame whose length
///    field or tail was damaged, e.g. by bytes missing from a capture. The price is that the
///    remaining bytes of the damaged frame are rescanned (and counted as garbage).
class ColaBFramer {
 public:
  explicit ColaBFramer(const ColaBFramerParams& params = {});

  /// Appends `bytes` to the stream and returns the frames completed by them, in stream order.
  std::vector<ColaBFrame> Feed(std::span<const uint8_t> bytes);

  /// The stream has a hole (lost TCP bytes, reconnect): drops any unfinished frame so it is not
  /// spliced with unrelated bytes. `next_stream_offset` is the offset of the next byte fed.
  void Discontinuity(uint64_t next_stream_offset);

  /// Forgets buffered bytes and counters.
  void Reset();

  const ColaBFramerStats& stats() const { return stats_; }
  /// Bytes buffered that do not yet form a complete frame.
  size_t buffered_bytes() const { return buffer_.size() - start_; }

 private:
  void DropFront(size_t n, bool garbage);
  void Compact();

  ColaBFramerParams params_;
  ColaBFramerStats stats_;
  uint64_t bad_checksums_handed_out_ = 0;  ///< stats_.bad_checksums at the last frame
  std::vector<uint8_t> buffer_;            ///< bytes received; [start_, size) not yet consumed
  size_t start_ = 0;
  uint64_t buffer_stream_offset_ = 0;  ///< stream offset of buffer_[0]
  bool in_resync_ = false;  ///< the current garbage run has already been counted as one resync
};

/// XOR of all payload bytes (the CoLa-B checksum).
uint8_t ColaBChecksum(std::span<const uint8_t> payload);

/// magic + BE length + payload + checksum. The payload must be < 4 GiB (asserted).
std::vector<uint8_t> BuildColaBFrame(std::span<const uint8_t> payload);

/// Big-endian appender for CoLa-B arguments and telegram bodies.
class ColaBWriter {
 public:
  ColaBWriter& U8(uint8_t v);
  ColaBWriter& U16(uint16_t v);
  ColaBWriter& U32(uint32_t v);
  ColaBWriter& I32(int32_t v);
  ColaBWriter& F32(float v);               ///< IEEE 754 single, big-endian
  ColaBWriter& Ascii(std::string_view s);  ///< raw characters, no length
  ColaBWriter& Bytes(std::span<const uint8_t> b);

  const std::vector<uint8_t>& bytes() const { return bytes_; }
  std::vector<uint8_t> Take() { return std::move(bytes_); }

 private:
  std::vector<uint8_t> bytes_;
};

/// A command payload: "<type> <name>", then " " and `args` if there are any. This is how
/// sick_scan_xd (SickScanCommon::convertAscii2BinaryCmd) and the SICK manuals encode binary
/// commands, e.g. "sEN LMDscandata" 0x20 0x01.
std::vector<uint8_t> BuildCommandPayload(std::string_view type,
                                         std::string_view name,
                                         std::span<const uint8_t> args = {});

/// SOPAS user levels and their password hashes as sick_scan_xd uses them.
inline constexpr uint8_t kUserLevelAuthorizedClient = 3;
inline constexpr uint32_t kPasswordAuthorizedClient = 0xF4724744;  ///< level 3 (LMS, TiM, MRS)
inline constexpr uint8_t kUserLevelService = 4;
inline constexpr uint32_t kPasswordService = 0x81BE23AA;  ///< level 4 (sick_scan_xd for some types)

/// "sMN SetAccessMode" + uint8 level + uint32 password hash (the hex string of the CoLa-A form,
/// sent as 4 binary bytes). Answer: "sAN SetAccessMode" + uint8 (1 = success).
std::vector<uint8_t> SetAccessModePayload(uint8_t level = kUserLevelAuthorizedClient,
                                          uint32_t password_hash = kPasswordAuthorizedClient);
/// "sEN LMDscandata" + uint8 (1 start / 0 stop the scan telegram stream).
std::vector<uint8_t> ScanDataEventPayload(bool enable);
/// "sRN LMDscandata": poll one telegram (answered by "sRA LMDscandata ...").
std::vector<uint8_t> PollScanDataPayload();
/// "sMN LMCstartmeas" / "sMN LMCstopmeas": start / stop the measurement (laser, motor).
std::vector<uint8_t> StartMeasurementPayload();
std::vector<uint8_t> StopMeasurementPayload();
/// "sMN Run": leave configuration mode, apply parameters.
std::vector<uint8_t> RunPayload();
/// "sRN DeviceIdent" and "sRN SCdevicestate".
std::vector<uint8_t> DeviceIdentPayload();
std::vector<uint8_t> DeviceStatePayload();

}  // namespace stevedore::sensors::lms4000
