#include "sensors/lms4000/pcapng.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <tuple>

#include "sensors/lms4000/cola_b.hpp"

// Formats: pcapng, IETF draft-ietf-opsawg-pcapng; classic pcap, draft-ietf-opsawg-pcap.

namespace stevedore::sensors::lms4000 {
namespace {

constexpr uint32_t kBlockSectionHeader = 0x0A0D0D0A;
constexpr uint32_t kBlockInterfaceDescription = 1;
constexpr uint32_t kBlockObsoletePacket = 2;
constexpr uint32_t kBlockSimplePacket = 3;
constexpr uint32_t kBlockEnhancedPacket = 6;
constexpr uint32_t kByteOrderMagic = 0x1A2B3C4D;
constexpr uint16_t kOptionEnd = 0;
constexpr uint16_t kOptionIfTsResol = 9;
constexpr uint16_t kOptionIfTsOffset = 14;
constexpr size_t kMaxFileBytes = size_t{4} << 30;

uint16_t Load16(const uint8_t* p, bool big) {
  return big ? static_cast<uint16_t>(p[0] << 8 | p[1]) : static_cast<uint16_t>(p[1] << 8 | p[0]);
}
uint32_t Load32(const uint8_t* p, bool big) {
  return big ? (uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | p[3])
             : (uint32_t{p[3]} << 24 | uint32_t{p[2]} << 16 | uint32_t{p[1]} << 8 | p[0]);
}
uint64_t Load64(const uint8_t* p, bool big) {
  const uint64_t a = Load32(p, big), b = Load32(p + 4, big);
  return big ? (a << 32 | b) : (b << 32 | a);
}
size_t Pad4(size_t n) { return (n + 3) & ~size_t{3}; }

std::string At(size_t offset) { return " at file offset " + std::to_string(offset); }

struct Interface {
  uint16_t link_type = 0;
  uint32_t snap_length = 0;
  long double units_per_second = 1e6L;  ///< if_tsresol; default microseconds
  int64_t offset_seconds = 0;           ///< if_tsoffset
};

/// Saturates instead of overflowing: a hostile if_tsresol / if_tsoffset cannot cause UB.
int64_t ToMicroseconds(uint64_t ts, const Interface& ifc) {
  const long double us = static_cast<long double>(ts) * 1e6L / ifc.units_per_second +
                         static_cast<long double>(ifc.offset_seconds) * 1e6L;
  constexpr long double kMax = 9.2e18L;  // just below INT64_MAX
  return static_cast<int64_t>(std::clamp(us, -kMax, kMax));
}

Status ParseInterfaceOptions(std::span<const uint8_t> opts,
                             bool big,
                             size_t file_offset,
                             Interface* ifc) {
  size_t pos = 0;
  while (pos + 4 <= opts.size()) {
    const uint16_t code = Load16(opts.data() + pos, big);
    const uint16_t length = Load16(opts.data() + pos + 2, big);
    pos += 4;
    if (code == kOptionEnd) break;
    if (length > opts.size() - pos)
      return DataLoss("pcapng: interface option " + std::to_string(code) + " declares " +
                      std::to_string(length) + " bytes, block has " +
                      std::to_string(opts.size() - pos) + At(file_offset + pos));
    const uint8_t* v = opts.data() + pos;
    if (code == kOptionIfTsResol && length >= 1) {
      const uint8_t r = v[0];
      const int exponent = r & 0x7F;
      if ((r & 0x80) ? exponent > 63 : exponent > 18)
        return DataLoss("pcapng: if_tsresol = " + std::to_string(r) + " is not supported" +
                        At(file_offset + pos));
      ifc->units_per_second = (r & 0x80) ? std::ldexp(1.0L, exponent) : std::pow(10.0L, exponent);
    } else if (code == kOptionIfTsOffset && length >= 8) {
      ifc->offset_seconds = static_cast<int64_t>(Load64(v, big));
    }
    pos += Pad4(length);
  }
  return {};
}

Expected<CaptureFile> ParsePcapng(std::span<const uint8_t> file) {
  CaptureFile out;
  std::vector<Interface> interfaces;
  bool big = false;
  bool in_section = false;
  size_t pos = 0;
  while (pos < file.size()) {
    if (file.size() - pos < 12) {
      out.truncated = true;
      break;
    }
    const uint8_t* b = file.data() + pos;
    uint32_t type = Load32(b, big);
    if (Load32(b, false) == kBlockSectionHeader) {
      type = kBlockSectionHeader;
      const uint32_t bom_le = Load32(b + 8, false);
      if (bom_le == kByteOrderMagic) {
        big = false;
      } else if (Load32(b + 8, true) == kByteOrderMagic) {
        big = true;
      } else {
        return DataLoss("pcapng: section header byte-order magic is " + std::to_string(bom_le) +
                        ", expected 0x1A2B3C4D in either byte order" + At(pos + 8));
      }
      in_section = true;
      interfaces.clear();
    } else if (!in_section) {
      return DataLoss("pcapng: file does not start with a section header block");
    }
    const uint32_t total = Load32(b + 4, big);
    if (total < 12 || total % 4 != 0)
      return DataLoss("pcapng: block type " + std::to_string(type) + " has total length " +
                      std::to_string(total) + ", must be >= 12 and a multiple of 4" + At(pos));
    if (total > file.size() - pos) {
      out.truncated = true;
      break;
    }
    if (Load32(b + total - 4, big) != total)
      return DataLoss("pcapng: block type " + std::to_string(type) + " length " +
                      std::to_string(total) + " does not match its trailing copy " +
                      std::to_string(Load32(b + total - 4, big)) + At(pos));
    ++out.blocks;
    std::span<const uint8_t> body(b + 8, total - 12);

    switch (type) {
      case kBlockSectionHeader: {
        if (body.size() < 16) return DataLoss("pcapng: section header too short" + At(pos));
        const uint16_t major = Load16(body.data() + 4, big);
        if (major != 1)
          return DataLoss("pcapng: section version " + std::to_string(major) +
                          " is not supported (expected 1)" + At(pos));
        break;
      }
      case kBlockInterfaceDescription: {
        if (body.size() < 8)
          return DataLoss("pcapng: interface description block too short" + At(pos));
        Interface ifc;
        ifc.link_type = Load16(body.data(), big);
        ifc.snap_length = Load32(body.data() + 4, big);
        if (Status st = ParseInterfaceOptions(body.subspan(8), big, pos + 16, &ifc); !st.ok())
          return st;
        interfaces.push_back(ifc);
        break;
      }
      case kBlockEnhancedPacket:
      case kBlockObsoletePacket: {
        if (body.size() < 20)
          return DataLoss("pcapng: packet block too short (" + std::to_string(body.size()) +
                          " bytes)" + At(pos));
        CapturedPacket pkt;
        pkt.interface_id =
            type == kBlockEnhancedPacket ? Load32(body.data(), big) : Load16(body.data(), big);
        const uint64_t ts =
            uint64_t{Load32(body.data() + 4, big)} << 32 | Load32(body.data() + 8, big);
        const uint32_t captured = Load32(body.data() + 12, big);
        pkt.original_length = Load32(body.data() + 16, big);
        if (captured > body.size() - 20)
          return DataLoss("pcapng: packet declares " + std::to_string(captured) +
                          " captured bytes, block holds " + std::to_string(body.size() - 20) +
                          At(pos));
        if (pkt.interface_id >= interfaces.size())
          return DataLoss("pcapng: packet on interface " + std::to_string(pkt.interface_id) +
                          ", only " + std::to_string(interfaces.size()) + " described" + At(pos));
        const Interface& ifc = interfaces[pkt.interface_id];
        pkt.link_type = ifc.link_type;
        pkt.timestamp_us = ToMicroseconds(ts, ifc);
        pkt.data.assign(body.begin() + 20, body.begin() + 20 + captured);
        out.packets.push_back(std::move(pkt));
        break;
      }
      case kBlockSimplePacket: {
        if (body.size() < 4) return DataLoss("pcapng: simple packet block too short" + At(pos));
        if (interfaces.empty())
          return DataLoss("pcapng: simple packet block before any interface" + At(pos));
        CapturedPacket pkt;
        pkt.original_length = Load32(body.data(), big);
        size_t captured = std::min<size_t>(pkt.original_length, body.size() - 4);
        if (interfaces[0].snap_length > 0)
          captured = std::min<size_t>(captured, interfaces[0].snap_length);
        pkt.link_type = interfaces[0].link_type;
        pkt.data.assign(body.begin() + 4, body.begin() + 4 + static_cast<std::ptrdiff_t>(captured));
        out.packets.push_back(std::move(pkt));
        break;
      }
      default:
        ++out.skipped_blocks;
        break;
    }
    pos += total;
  }
  return out;
}

Expected<CaptureFile> ParsePcap(std::span<const uint8_t> file) {
  if (file.size() < 24)
    return DataLoss("pcap: file header needs 24 bytes, file has " + std::to_string(file.size()));
  const uint32_t magic = Load32(file.data(), false);
  bool big = false, nanos = false;
  if (magic == 0xA1B2C3D4) {
  } else if (magic == 0xD4C3B2A1) {
    big = true;
  } else if (magic == 0xA1B23C4D) {
    nanos = true;
  } else if (magic == 0x4D3CB2A1) {
    big = nanos = true;
  } else {
    return DataLoss("pcap: bad magic");
  }
  CaptureFile out;
  const uint16_t link_type = static_cast<uint16_t>(Load32(file.data() + 20, big) & 0xFFFF);
  size_t pos = 24;
  while (pos < file.size()) {
    if (file.size() - pos < 16) {
      out.truncated = true;
      break;
    }
    const uint8_t* r = file.data() + pos;
    const uint32_t captured = Load32(r + 8, big);
    if (captured > file.size() - pos - 16) {
      out.truncated = true;
      break;
    }
    CapturedPacket pkt;
    pkt.link_type = link_type;
    pkt.timestamp_us = int64_t{Load32(r, big)} * 1000000 +
                       (nanos ? Load32(r + 4, big) / 1000 : Load32(r + 4, big));
    pkt.original_length = Load32(r + 12, big);
    pkt.data.assign(r + 16, r + 16 + captured);
    out.packets.push_back(std::move(pkt));
    ++out.blocks;
    pos += 16 + size_t{captured};
  }
  return out;
}

// ---- packet decoding ------------------------------------------------------------------------

struct Segment {
  uint32_t src_ip = 0, dst_ip = 0;
  uint16_t src_port = 0, dst_port = 0;
  uint32_t seq = 0;
  bool syn = false;
  bool truncated = false;
  std::span<const uint8_t> payload;
};

enum class DecodeResult { kTcp, kNonIp, kNonTcp, kFragment, kMalformed };

DecodeResult DecodeTcp(const CapturedPacket& pkt, Segment* seg) {
  std::span<const uint8_t> d(pkt.data);
  size_t ip = 0;
  switch (pkt.link_type) {
    case kLinkTypeEthernet: {
      if (d.size() < 14) return DecodeResult::kMalformed;
      size_t type_at = 12;
      uint16_t ether_type = Load16(d.data() + type_at, true);
      for (int tags = 0; tags < 2 && (ether_type == 0x8100 || ether_type == 0x88A8); ++tags) {
        type_at += 4;
        if (d.size() < type_at + 2) return DecodeResult::kMalformed;
        ether_type = Load16(d.data() + type_at, true);
      }
      if (ether_type != 0x0800) return DecodeResult::kNonIp;
      ip = type_at + 2;
      break;
    }
    case kLinkTypeLinuxSll:
      if (d.size() < 16) return DecodeResult::kMalformed;
      if (Load16(d.data() + 14, true) != 0x0800) return DecodeResult::kNonIp;
      ip = 16;
      break;
    case kLinkTypeRaw:
    case kLinkTypeIpv4:
      ip = 0;
      break;
    default:
      return DecodeResult::kNonIp;
  }
  if (d.size() < ip + 20) return DecodeResult::kMalformed;
  const uint8_t* h = d.data() + ip;
  if ((h[0] >> 4) != 4) return DecodeResult::kNonIp;
  const size_t ihl = size_t{h[0] & 0x0Fu} * 4;
  const size_t total = Load16(h + 2, true);
  if (ihl < 20 || total < ihl || d.size() < ip + ihl) return DecodeResult::kMalformed;
  const uint16_t frag = Load16(h + 6, true);
  if ((frag & 0x2000) || (frag & 0x1FFF)) return DecodeResult::kFragment;
  if (h[9] != 6) return DecodeResult::kNonTcp;
  // The IP total length excludes Ethernet padding; the captured bytes may end earlier (snaplen).
  const size_t ip_end_on_wire = ip + total;
  const size_t ip_end = std::min(ip_end_on_wire, d.size());
  const size_t tcp = ip + ihl;
  if (ip_end < tcp + 20) return DecodeResult::kMalformed;
  const uint8_t* t = d.data() + tcp;
  const size_t data_offset = static_cast<size_t>(t[12] >> 4) * 4;
  if (data_offset < 20 || tcp + data_offset > ip_end) return DecodeResult::kMalformed;
  seg->src_ip = Load32(h + 12, true);
  seg->dst_ip = Load32(h + 16, true);
  seg->src_port = Load16(t, true);
  seg->dst_port = Load16(t + 2, true);
  seg->seq = Load32(t + 4, true);
  seg->syn = (t[13] & 0x02) != 0;
  seg->truncated = ip_end < ip_end_on_wire;
  seg->payload = d.subspan(tcp + data_offset, ip_end - tcp - data_offset);
  return DecodeResult::kTcp;
}

struct PendingSegment {
  int64_t rel = 0;  ///< unwrapped sequence number of payload[0]
  size_t order = 0;
  std::span<const uint8_t> payload;
};

struct PendingStream {
  TcpStream stream;
  bool have_isn = false;
  int64_t start = 0;  ///< rel of the first stream byte (ISN + 1) if the SYN was seen
  bool have_last = false;
  uint32_t last_seq = 0;  ///< for unwrapping
  int64_t last_rel = 0;
  std::vector<PendingSegment> segments;
};

int64_t Unwrap(PendingStream& ps, uint32_t seq) {
  if (!ps.have_last) {
    ps.have_last = true;
    ps.last_seq = seq;
    ps.last_rel = 0;
    return 0;
  }
  ps.last_rel += static_cast<int32_t>(seq - ps.last_seq);
  ps.last_seq = seq;
  return ps.last_rel;
}

void Assemble(PendingStream& ps) {
  TcpStream& s = ps.stream;
  auto& segs = ps.segments;
  int64_t max_start = std::numeric_limits<int64_t>::min();
  for (const auto& g : segs) {
    if (g.rel < max_start) ++s.out_of_order_segments;
    max_start = std::max(max_start, g.rel);
  }
  std::stable_sort(segs.begin(), segs.end(),
                   [](const PendingSegment& a, const PendingSegment& b) { return a.rel < b.rel; });
  if (segs.empty()) return;
  const int64_t start = ps.have_isn ? std::min(ps.start, segs.front().rel) : segs.front().rel;
  int64_t cursor = start;
  TcpChunk chunk;
  bool chunk_open = false;
  for (const auto& g : segs) {
    int64_t b = g.rel;
    const int64_t e = g.rel + static_cast<int64_t>(g.payload.size());
    if (e <= cursor) {
      s.duplicate_bytes += g.payload.size();
      continue;
    }
    size_t skip = 0;
    if (b < cursor) {
      skip = static_cast<size_t>(cursor - b);
      s.duplicate_bytes += skip;
      b = cursor;
    }
    if (b > cursor) {
      s.gap_bytes += static_cast<uint64_t>(b - cursor);
      if (chunk_open) s.chunks.push_back(std::move(chunk));
      chunk = {};
      chunk_open = false;
    }
    if (!chunk_open) {
      chunk.stream_offset = static_cast<uint64_t>(b - start);
      chunk_open = true;
    }
    chunk.bytes.insert(chunk.bytes.end(), g.payload.begin() + static_cast<std::ptrdiff_t>(skip),
                       g.payload.end());
    s.bytes += g.payload.size() - skip;
    cursor = e;
  }
  if (chunk_open) s.chunks.push_back(std::move(chunk));
}

std::string Ip(uint32_t ip) {
  return std::to_string(ip >> 24) + "." + std::to_string((ip >> 16) & 0xFF) + "." +
         std::to_string((ip >> 8) & 0xFF) + "." + std::to_string(ip & 0xFF);
}

}  // namespace

Expected<CaptureFile> ParseCapture(std::span<const uint8_t> file) {
  if (file.size() < 4)
    return DataLoss("capture has " + std::to_string(file.size()) +
                    " bytes, too short for a pcapng or pcap header");
  const uint32_t magic = Load32(file.data(), false);
  if (magic == kBlockSectionHeader) return ParsePcapng(file);
  if (magic == 0xA1B2C3D4 || magic == 0xD4C3B2A1 || magic == 0xA1B23C4D || magic == 0x4D3CB2A1)
    return ParsePcap(file);
  return DataLoss(
      "not a pcapng or pcap capture (first 4 bytes are neither 0A 0D 0D 0A nor a "
      "pcap magic)");
}

Expected<CaptureFile> ReadCaptureFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return NotFound(path + ": cannot open");
  const std::streamoff size = in.tellg();
  if (size < 0) return DataLoss(path + ": cannot determine the file size");
  if (static_cast<uint64_t>(size) > kMaxFileBytes)
    return ResourceExhausted(path + ": " + std::to_string(size) + " bytes, captures over " +
                             std::to_string(kMaxFileBytes) + " bytes are not supported");
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  in.seekg(0);
  if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), size))
    return DataLoss(path + ": read failed");
  auto parsed = ParseCapture(bytes);
  if (!parsed.ok()) return Status(parsed.status().code(), path + ": " + parsed.status().message());
  return parsed;
}

std::string TcpStream::Name() const {
  return Ip(src_ip) + ":" + std::to_string(src_port) + " -> " + Ip(dst_ip) + ":" +
         std::to_string(dst_port);
}

std::vector<uint8_t> TcpStream::Concatenated() const {
  std::vector<uint8_t> out;
  out.reserve(bytes);
  for (const auto& c : chunks) out.insert(out.end(), c.bytes.begin(), c.bytes.end());
  return out;
}

std::vector<TcpStream> ReassembleTcpStreams(const std::vector<CapturedPacket>& packets,
                                            TcpReassemblyStats* stats) {
  TcpReassemblyStats local;
  TcpReassemblyStats& st = stats ? *stats : local;
  std::vector<PendingStream> pending;
  std::map<std::tuple<uint32_t, uint16_t, uint32_t, uint16_t>, size_t> by_key;

  for (size_t i = 0; i < packets.size(); ++i) {
    ++st.packets;
    Segment seg;
    switch (DecodeTcp(packets[i], &seg)) {
      case DecodeResult::kTcp:
        break;
      case DecodeResult::kNonIp:
        ++st.non_ip;
        continue;
      case DecodeResult::kNonTcp:
        ++st.non_tcp;
        continue;
      case DecodeResult::kFragment:
        ++st.fragments;
        continue;
      case DecodeResult::kMalformed:
        ++st.malformed;
        continue;
    }
    ++st.tcp_segments;
    const auto key = std::make_tuple(seg.src_ip, seg.src_port, seg.dst_ip, seg.dst_port);
    auto it = by_key.find(key);
    bool new_stream = it == by_key.end();
    if (!new_stream && seg.syn) {
      // A SYN on a known 4-tuple starts a new connection unless it repeats the first SYN.
      const PendingStream& old = pending[it->second];
      new_stream = !old.have_isn ||
                   old.start != old.last_rel + static_cast<int32_t>(seg.seq - old.last_seq) + 1;
    }
    if (new_stream) {
      PendingStream ps;
      ps.stream.src_ip = seg.src_ip;
      ps.stream.dst_ip = seg.dst_ip;
      ps.stream.src_port = seg.src_port;
      ps.stream.dst_port = seg.dst_port;
      ps.stream.first_timestamp_us = packets[i].timestamp_us;
      pending.push_back(std::move(ps));
      by_key[key] = pending.size() - 1;
      it = by_key.find(key);
    }
    PendingStream& ps = pending[it->second];
    int64_t rel = Unwrap(ps, seg.seq);
    if (seg.syn) {
      ++rel;  // the SYN occupies one sequence number
      if (!ps.have_isn) {
        ps.have_isn = true;
        ps.start = rel;
      }
    }
    if (seg.payload.empty()) continue;
    ++ps.stream.segments;
    if (seg.truncated) ++ps.stream.truncated_segments;
    ps.segments.push_back({rel, i, seg.payload});
  }

  std::vector<TcpStream> out;
  out.reserve(pending.size());
  for (auto& ps : pending) {
    Assemble(ps);
    out.push_back(std::move(ps.stream));
  }
  return out;
}

Expected<std::vector<TcpStream>> SelectDeviceStreams(std::vector<TcpStream> streams,
                                                     const DeviceStreamParams& params) {
  std::vector<TcpStream> from_port;
  for (auto& s : streams)
    if (s.src_port == params.device_port && s.bytes > 0) from_port.push_back(std::move(s));
  if (!from_port.empty()) return from_port;

  std::string why = "no TCP stream with payload from port " + std::to_string(params.device_port);
  if (params.auto_detect) {
    size_t best = streams.size();
    size_t best_count = 0;
    for (size_t i = 0; i < streams.size(); ++i) {
      size_t count = 0;
      for (const auto& c : streams[i].chunks)
        for (auto p = c.bytes.begin(); (p = std::search(p, c.bytes.end(), kColaBMagic.begin(),
                                                        kColaBMagic.end())) != c.bytes.end();
             p += kColaBMagic.size())
          ++count;
      if (count > best_count) {
        best_count = count;
        best = i;
      }
    }
    if (best < streams.size()) return std::vector<TcpStream>{std::move(streams[best])};
    why += " and none containing the CoLa-B magic 02 02 02 02";
  }
  return NotFound(why + " (" + std::to_string(streams.size()) + " TCP streams in the capture)");
}

}  // namespace stevedore::sensors::lms4000
