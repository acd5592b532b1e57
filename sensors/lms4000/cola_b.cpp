#include "sensors/lms4000/cola_b.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cstring>
#include <limits>

namespace stevedore::sensors::lms4000 {

Status ColaBFramerParams::Validate() const {
  if (max_payload_bytes < 1) return InvalidArgument("cola_b.max_payload_bytes = 0, must be >= 1");
  if (max_payload_bytes > std::numeric_limits<uint32_t>::max())
    return InvalidArgument("cola_b.max_payload_bytes = " + std::to_string(max_payload_bytes) +
                           ", must be <= 4294967295 (the length field is 32 bits)");
  return {};
}

ColaBFramer::ColaBFramer(const ColaBFramerParams& params) : params_(params) {
  assert(params_.Validate().ok());
}

void ColaBFramer::Reset() {
  stats_ = {};
  buffer_.clear();
  start_ = 0;
  buffer_stream_offset_ = 0;
  in_resync_ = false;
}

void ColaBFramer::Discontinuity(uint64_t next_stream_offset) {
  stats_.discarded_partial_bytes += buffered_bytes();
  buffer_.clear();
  start_ = 0;
  buffer_stream_offset_ = next_stream_offset;
  bad_checksums_handed_out_ = stats_.bad_checksums;  // they belong to the old stream
}

void ColaBFramer::DropFront(size_t n, bool garbage) {
  assert(n <= buffered_bytes());
  start_ += n;
  if (garbage) stats_.garbage_bytes += n;
}

void ColaBFramer::Compact() {
  if (start_ == buffer_.size()) {
    buffer_stream_offset_ += start_;
    buffer_.clear();
    start_ = 0;
  } else if (start_ >= 4096 && start_ * 2 >= buffer_.size()) {
    buffer_stream_offset_ += start_;
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
}

std::vector<ColaBFrame> ColaBFramer::Feed(std::span<const uint8_t> bytes) {
  std::vector<ColaBFrame> frames;
  stats_.bytes_fed += bytes.size();
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());

  auto count_resync = [this] {
    if (!in_resync_) ++stats_.resyncs;
    in_resync_ = true;
  };

  while (true) {
    const uint8_t* data = buffer_.data() + start_;
    const size_t avail = buffer_.size() - start_;

    // 1. Find the magic. Without one, keep only a tail that may be the start of a magic.
    size_t magic_at = avail;
    for (size_t i = 0; i + kColaBMagic.size() <= avail; ++i) {
      const void* hit = std::memchr(data + i, 0x02, avail - i);
      if (!hit) break;
      i = static_cast<size_t>(static_cast<const uint8_t*>(hit) - data);
      if (i + kColaBMagic.size() > avail) break;
      if (std::memcmp(data + i, kColaBMagic.data(), kColaBMagic.size()) == 0) {
        magic_at = i;
        break;
      }
    }
    if (magic_at == avail) {
      size_t keep = 0;  // trailing 0x02 bytes, at most 3: a magic split across reads
      while (keep < std::min<size_t>(avail, kColaBMagic.size() - 1) &&
             data[avail - 1 - keep] == 0x02)
        ++keep;
      if (avail - keep > 0) {
        count_resync();
        DropFront(avail - keep, /*garbage=*/true);
      }
      break;
    }
    if (magic_at > 0) {
      count_resync();
      DropFront(magic_at, /*garbage=*/true);
      continue;
    }

    // 2. Magic at the front: read the length.
    if (avail < kColaBHeaderBytes) break;
    const uint32_t length = (uint32_t{data[4]} << 24) | (uint32_t{data[5]} << 16) |
                            (uint32_t{data[6]} << 8) | uint32_t{data[7]};
    if (length > params_.max_payload_bytes) {
      ++stats_.oversized;
      count_resync();
      DropFront(1, /*garbage=*/true);
      continue;
    }
    const size_t frame_bytes = size_t{length} + kColaBOverheadBytes;
    if (avail < frame_bytes) break;  // wait for the rest

    // 3. Verify the checksum.
    std::span<const uint8_t> payload(data + kColaBHeaderBytes, length);
    if (ColaBChecksum(payload) != data[frame_bytes - 1]) {
      ++stats_.bad_checksums;
      count_resync();
      DropFront(1, /*garbage=*/true);
      continue;
    }
    ColaBFrame frame;
    frame.stream_offset = buffer_stream_offset_ + start_;
    frame.payload.assign(payload.begin(), payload.end());
    frame.bad_checksums_before = stats_.bad_checksums - bad_checksums_handed_out_;
    bad_checksums_handed_out_ = stats_.bad_checksums;
    frames.push_back(std::move(frame));
    ++stats_.frames;
    in_resync_ = false;
    DropFront(frame_bytes, /*garbage=*/false);
  }
  Compact();
  return frames;
}

uint8_t ColaBChecksum(std::span<const uint8_t> payload) {
  uint8_t x = 0;
  for (uint8_t b : payload) x ^= b;
  return x;
}

std::vector<uint8_t> BuildColaBFrame(std::span<const uint8_t> payload) {
  assert(payload.size() <= std::numeric_limits<uint32_t>::max());
  ColaBWriter w;
  w.Bytes(kColaBMagic).U32(static_cast<uint32_t>(payload.size())).Bytes(payload);
  w.U8(ColaBChecksum(payload));
  return w.Take();
}

ColaBWriter& ColaBWriter::U8(uint8_t v) {
  bytes_.push_back(v);
  return *this;
}
ColaBWriter& ColaBWriter::U16(uint16_t v) {
  bytes_.push_back(static_cast<uint8_t>(v >> 8));
  bytes_.push_back(static_cast<uint8_t>(v));
  return *this;
}
ColaBWriter& ColaBWriter::U32(uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) bytes_.push_back(static_cast<uint8_t>(v >> shift));
  return *this;
}
ColaBWriter& ColaBWriter::I32(int32_t v) { return U32(static_cast<uint32_t>(v)); }
ColaBWriter& ColaBWriter::F32(float v) { return U32(std::bit_cast<uint32_t>(v)); }
ColaBWriter& ColaBWriter::Ascii(std::string_view s) {
  bytes_.insert(bytes_.end(), s.begin(), s.end());
  return *this;
}
ColaBWriter& ColaBWriter::Bytes(std::span<const uint8_t> b) {
  bytes_.insert(bytes_.end(), b.begin(), b.end());
  return *this;
}

std::vector<uint8_t> BuildCommandPayload(std::string_view type,
                                         std::string_view name,
                                         std::span<const uint8_t> args) {
  ColaBWriter w;
  w.Ascii(type).Ascii(" ").Ascii(name);
  if (!args.empty()) w.Ascii(" ").Bytes(args);
  return w.Take();
}

std::vector<uint8_t> SetAccessModePayload(uint8_t level, uint32_t password_hash) {
  ColaBWriter args;
  args.U8(level).U32(password_hash);
  return BuildCommandPayload("sMN", "SetAccessMode", args.bytes());
}

std::vector<uint8_t> ScanDataEventPayload(bool enable) {
  const uint8_t arg = enable ? 1 : 0;
  return BuildCommandPayload("sEN", "LMDscandata", std::span<const uint8_t>(&arg, 1));
}

std::vector<uint8_t> PollScanDataPayload() { return BuildCommandPayload("sRN", "LMDscandata"); }
std::vector<uint8_t> StartMeasurementPayload() {
  return BuildCommandPayload("sMN", "LMCstartmeas");
}
std::vector<uint8_t> StopMeasurementPayload() { return BuildCommandPayload("sMN", "LMCstopmeas"); }
std::vector<uint8_t> RunPayload() { return BuildCommandPayload("sMN", "Run"); }
std::vector<uint8_t> DeviceIdentPayload() { return BuildCommandPayload("sRN", "DeviceIdent"); }
std::vector<uint8_t> DeviceStatePayload() { return BuildCommandPayload("sRN", "SCdevicestate"); }

}  // namespace stevedore::sensors::lms4000
