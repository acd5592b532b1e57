#include "record/recording.hpp"

#include <fcntl.h>
#include <google/protobuf/stubs/common.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>

#include "proto/convert.hpp"
#include "record/crc32c.hpp"
#include "vision/detect/detect_params.hpp"

#ifndef STEVEDORE_VERSION
#define STEVEDORE_VERSION "unknown"
#endif

namespace stevedore::record {

namespace fs = std::filesystem;

namespace {

/// A stored parameter is the file's text and may hold any byte; the error that quotes it must
/// stay one line: control characters become \xNN.
std::string Printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c != 0x7F) {
      out += ch;
      continue;
    }
    char esc[5];
    std::snprintf(esc, sizeof esc, "\\x%02x", c);
    out += esc;
  }
  return out;
}

// docs/recording-format.md: "\x89STVREC\n". The high first byte catches 7-bit transfers, the
// final LF catches CRLF translation, as PNG's signature does.
constexpr char kMagic[8] = {'\x89', 'S', 'T', 'V', 'R', 'E', 'C', '\n'};
constexpr size_t kFileHeaderBytes = 16;
constexpr size_t kFrameHeaderBytes = 8;
constexpr size_t kCrcBytes = 4;
constexpr uint32_t kEndPayloadBytes = 16;
// A frame longer than this is refused by the writer; readers accept any u32.
constexpr uint64_t kMaxFrameBytes = 0xFFFFFFFFull;

void PutU16(std::string& out, uint16_t v) {
  out.push_back(static_cast<char>(v & 0xFF));
  out.push_back(static_cast<char>(v >> 8));
}
void PutU32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void PutU64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
uint16_t GetU16(const char* p) {
  return static_cast<uint16_t>(static_cast<unsigned char>(p[0]) |
                               (static_cast<unsigned char>(p[1]) << 8));
}
uint32_t GetU32(const char* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}
uint64_t GetU64(const char* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

std::string Hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", v);
  return buf;
}

std::string HostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

int64_t NowUnixUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// Sends the bytes of a recording to `sink` in order, computing every checksum on the way.
using Sink = std::function<Status(const char*, size_t)>;

class FrameWriter {
 public:
  explicit FrameWriter(Sink sink) : sink_(std::move(sink)) {}

  Status FileHeader() {
    std::string h(kMagic, sizeof kMagic);
    PutU32(h, kFormatVersion);
    PutU32(h, Crc32c(h.data(), h.size()));
    return Emit(h.data(), h.size());
  }

  Status Frame(FrameType type, const std::string& payload) {
    if (payload.size() > kMaxFrameBytes)
      return ResourceExhausted(FrameTypeName(static_cast<uint16_t>(type)) + " frame of " +
                               std::to_string(payload.size()) + " bytes exceeds 4 GiB");
    std::string h;
    PutU16(h, static_cast<uint16_t>(type));
    PutU16(h, 0);  // flags, reserved
    PutU32(h, static_cast<uint32_t>(payload.size()));
    uint32_t crc = Crc32c(h.data(), h.size());
    crc = Crc32cExtend(crc, payload.data(), payload.size());
    std::string tail;
    PutU32(tail, crc);
    if (Status s = Emit(h.data(), h.size()); !s.ok()) return s;
    if (Status s = Emit(payload.data(), payload.size()); !s.ok()) return s;
    if (Status s = Emit(tail.data(), tail.size()); !s.ok()) return s;
    ++frames_;
    return {};
  }

  Status End() {
    std::string p;
    PutU32(p, frames_);
    PutU32(p, file_crc_);
    PutU64(p, offset_);
    return Frame(FrameType::kEnd, p);
  }

 private:
  Status Emit(const char* data, size_t size) {
    file_crc_ = Crc32cExtend(file_crc_, data, size);
    offset_ += size;
    return sink_(data, size);
  }

  Sink sink_;
  uint32_t frames_ = 0;
  uint32_t file_crc_ = 0;
  uint64_t offset_ = 0;
};

Status WriteFrames(const CycleRecord& cycle, Sink sink) {
  v1::RecordingHeader header = cycle.header;
  if (header.created_unix_us() == 0) header.set_created_unix_us(NowUnixUs());
  if (header.software_version().empty()) header.set_software_version(SoftwareVersion());
  if (header.host().empty()) header.set_host(HostName());
  auto& versions = *header.mutable_versions();
  if (!versions.count("stevedore")) versions["stevedore"] = STEVEDORE_VERSION;
  if (!versions.count("format")) versions["format"] = std::to_string(kFormatVersion);
  if (!versions.count("protobuf"))
    versions["protobuf"] = google::protobuf::internal::VersionString(GOOGLE_PROTOBUF_VERSION);

  FrameWriter w(std::move(sink));
  if (Status s = w.FileHeader(); !s.ok()) return s;
  if (Status s = w.Frame(FrameType::kHeader, header.SerializeAsString()); !s.ok()) return s;
  if (!cycle.config_yaml.empty() || !cycle.detect_params.empty() || !cycle.parameter_set.empty() ||
      !cycle.catalogue.empty()) {
    v1::RecordingConfig config;
    config.set_cell_yaml(cycle.config_yaml);
    for (const std::string& p : cycle.detect_params) config.add_detect_params(p);
    for (const BoxCatalogueEntry& e : cycle.catalogue) {
      v1::CatalogueEntry* c = config.add_catalogue();
      c->set_name(e.name);
      c->set_width_m(e.width_m);
      c->set_height_m(e.height_m);
      c->set_depth_m(e.depth_m);
      c->set_tolerance_m(e.tolerance_m);
    }
    config.set_parameter_set(cycle.parameter_set);
    if (Status s = w.Frame(FrameType::kConfig, config.SerializeAsString()); !s.ok()) return s;
  }
  if (!cycle.ground_truth_json.empty()) {
    v1::RecordingGroundTruth truth;
    truth.set_json(cycle.ground_truth_json);
    if (Status s = w.Frame(FrameType::kGroundTruth, truth.SerializeAsString()); !s.ok()) return s;
  }
  if (cycle.has_raw)
    if (Status s = w.Frame(FrameType::kRawTelegrams, cycle.raw.SerializeAsString()); !s.ok())
      return s;
  if (cycle.scan.rows() * cycle.scan.cols() > 0) {
    if (Status s = w.Frame(FrameType::kScan, cycle.scan.SerializeAsString()); !s.ok()) return s;
  } else if (cycle.native_scan) {
    v1::Scan msg;
    wire::ScanToProto(*cycle.native_scan, &msg);
    if (Status s = w.Frame(FrameType::kScan, msg.SerializeAsString()); !s.ok()) return s;
  }
  if (cycle.has_result)
    if (Status s = w.Frame(FrameType::kResult, cycle.result.SerializeAsString()); !s.ok()) return s;
  return w.End();
}

Status IoError(const std::string& what, int err) {
  const std::string m = what + ": " + std::strerror(err);
  if (err == ENOSPC || err == EFBIG || err == EDQUOT) return ResourceExhausted(m);
  return {StatusCode::kUnavailable, m};
}

}  // namespace

std::string FrameTypeName(uint16_t type) {
  switch (static_cast<FrameType>(type)) {
    case FrameType::kHeader:
      return "header";
    case FrameType::kScan:
      return "scan";
    case FrameType::kRawTelegrams:
      return "raw_telegrams";
    case FrameType::kConfig:
      return "config";
    case FrameType::kResult:
      return "result";
    case FrameType::kGroundTruth:
      return "ground_truth";
    case FrameType::kEnd:
      return "end";
  }
  char buf[16];
  std::snprintf(buf, sizeof buf, "type 0x%04x", type);
  return buf;
}

std::string SoftwareVersion() {
  return std::string("stevedore ") + STEVEDORE_VERSION + " (gcc " + __VERSION__ + ", protobuf " +
         google::protobuf::internal::VersionString(GOOGLE_PROTOBUF_VERSION) + ")";
}

Expected<DetectParams> StoredParams(const CycleRecord& cycle) {
  DetectParams p;
  if (Status s = ApplyDetectOverrides(p, cycle.detect_params); !s.ok()) {
    return Status(s.code(), "stored parameters: " + Printable(s.message()));
  }
  p.catalogue = cycle.catalogue;
  if (Status s = ValidateCatalogue(p.catalogue); !s.ok()) {
    return Status(s.code(), "stored catalogue: " + Printable(s.message()));
  }
  return p;
}

CycleRecord MakeCycle(std::shared_ptr<const Scan> scan,
                      const DetectParams& params,
                      v1::DetectResult result,
                      std::string config_yaml,
                      std::string parameter_set) {
  CycleRecord c;
  c.header.set_source(result.source());
  c.header.set_sequence(result.sequence());
  c.header.set_result_id(result.result_id());
  c.native_scan = std::move(scan);
  for (const DetectParamInfo& p : ListDetectParams(params))
    c.detect_params.push_back(p.name + "=" + p.value);
  c.catalogue = params.catalogue;
  c.config_yaml = std::move(config_yaml);
  c.parameter_set = parameter_set.empty() ? result.parameter_set() : std::move(parameter_set);
  c.has_result = true;
  c.result = std::move(result);
  return c;
}

Expected<std::string> SerializeRecording(const CycleRecord& cycle) {
  std::string out;
  Status s = WriteFrames(cycle, [&](const char* d, size_t n) {
    out.append(d, n);
    return Status{};
  });
  if (!s.ok()) return s;
  return out;
}

Status WriteRecording(const std::string& path, const CycleRecord& cycle, uint64_t* bytes_written) {
  const fs::path final_path(path);
  const fs::path dir = final_path.has_parent_path() ? final_path.parent_path() : fs::path(".");
  const std::string tmp = (dir / ("." + final_path.filename().string() + ".tmp")).string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return IoError(tmp + ": cannot create", errno);
  uint64_t total = 0;
  Status s = WriteFrames(cycle, [&](const char* d, size_t n) -> Status {
    while (n > 0) {
      const ssize_t k = ::write(fd, d, n);
      if (k < 0) {
        if (errno == EINTR) continue;
        return IoError(tmp + ": write failed after " + std::to_string(total) + " bytes", errno);
      }
      d += k;
      n -= static_cast<size_t>(k);
      total += static_cast<uint64_t>(k);
    }
    return Status{};
  });
  if (s.ok() && ::fsync(fd) != 0) s = IoError(tmp + ": fsync failed", errno);
  if (::close(fd) != 0 && s.ok()) s = IoError(tmp + ": close failed", errno);
  if (s.ok() && ::rename(tmp.c_str(), path.c_str()) != 0)
    s = IoError(tmp + ": cannot rename to " + path, errno);
  if (!s.ok()) {
    ::unlink(tmp.c_str());
    return s;
  }
  // The rename is durable only once the directory entry is on disk.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return IoError(dir.string() + ": cannot open directory to fsync", errno);
  const int rc = ::fsync(dfd);
  const int err = errno;
  ::close(dfd);
  if (rc != 0) return IoError(dir.string() + ": fsync of directory failed", err);
  if (bytes_written) *bytes_written = total;
  return {};
}

Expected<CycleRecord> ParseRecording(const std::string& bytes,
                                     const std::string& name,
                                     RecordingInfo* info) {
  auto loss = [&](const std::string& m) { return DataLoss(name + ": " + m); };
  const size_t size = bytes.size();
  const char* data = bytes.data();
  if (std::memcmp(data, kMagic, std::min(size, sizeof kMagic)) != 0)
    return InvalidArgument(name + ": not a Stevedore recording (magic)");
  if (size < kFileHeaderBytes)
    return loss("truncated: the file header needs " + std::to_string(kFileHeaderBytes) +
                " bytes, the file has " + std::to_string(size));
  const uint32_t header_crc = Crc32c(data, 12);
  if (GetU32(data + 12) != header_crc)
    return loss("checksum mismatch in the file header: stored " + Hex32(GetU32(data + 12)) +
                ", computed " + Hex32(header_crc));
  const uint32_t version = GetU32(data + 8);
  if (version == 0) return loss("format version 0 is not valid");
  if (version > kFormatVersion)
    return FailedPrecondition(name + ": format version " + std::to_string(version) +
                              " is newer than this reader (" + std::to_string(kFormatVersion) +
                              ")");
  RecordingInfo local;
  RecordingInfo& inf = info ? *info : local;
  inf = {};
  inf.format_version = version;
  inf.file_bytes = size;

  CycleRecord out;
  bool have_header = false, have_scan = false, have_config = false, have_truth = false;
  size_t pos = kFileHeaderBytes;
  uint32_t k = 0;  // frames read so far
  std::string last = "file header";
  while (true) {
    const size_t remain = size - pos;
    const std::string frame = "frame " + std::to_string(k + 1);
    if (remain == 0)
      return loss("truncated: no end frame after " +
                  (k == 0 ? std::string("the file header")
                          : "frame " + std::to_string(k) + " (" + last + ")"));
    if (remain < kFrameHeaderBytes)
      return loss("truncated: " + frame + " header needs 8 bytes, " + std::to_string(remain) +
                  " remain");
    const uint16_t type = GetU16(data + pos);
    const uint32_t length = GetU32(data + pos + 4);
    const std::string tname = FrameTypeName(type);
    const std::string where = frame + " (" + tname + ")";
    if (remain - kFrameHeaderBytes < static_cast<uint64_t>(length) + kCrcBytes)
      return loss("truncated: " + where + " announces " + std::to_string(length) +
                  " payload bytes + 4 checksum bytes, " +
                  std::to_string(remain - kFrameHeaderBytes) + " remain");
    const char* payload = data + pos + kFrameHeaderBytes;
    const uint32_t stored = GetU32(payload + length);
    const uint32_t computed = Crc32c(data + pos, kFrameHeaderBytes + length);
    if (stored != computed)
      return loss("checksum mismatch in " + where + ": stored " + Hex32(stored) + ", computed " +
                  Hex32(computed));
    inf.frames.push_back({type, pos, length, stored});
    if (k == 0 && type != static_cast<uint16_t>(FrameType::kHeader))
      return loss(where + ": the first frame must be the header");
    auto parse = [&](google::protobuf::MessageLite& msg) -> Status {
      if (!msg.ParseFromArray(payload, static_cast<int>(length)))
        return loss(where + ": payload is not a valid " + msg.GetTypeName());
      return {};
    };
    auto once = [&](bool& seen) -> Status {
      if (seen) return loss(where + ": a second " + tname + " frame");
      seen = true;
      return {};
    };
    Status s;
    switch (static_cast<FrameType>(type)) {
      case FrameType::kHeader:
        if (s = once(have_header); s.ok()) s = parse(out.header);
        break;
      case FrameType::kScan:
        if (s = once(have_scan); s.ok()) s = parse(out.scan);
        break;
      case FrameType::kRawTelegrams:
        if (s = once(out.has_raw); s.ok()) s = parse(out.raw);
        break;
      case FrameType::kConfig: {
        v1::RecordingConfig config;
        if (s = once(have_config); s.ok()) s = parse(config);
        if (s.ok()) {
          out.config_yaml = config.cell_yaml();
          out.detect_params.assign(config.detect_params().begin(), config.detect_params().end());
          for (const v1::CatalogueEntry& c : config.catalogue()) {
            out.catalogue.push_back(
                {c.name(), c.width_m(), c.height_m(), c.depth_m(), c.tolerance_m()});
          }
          out.parameter_set = config.parameter_set();
        }
        break;
      }
      case FrameType::kResult:
        if (s = once(out.has_result); s.ok()) s = parse(out.result);
        break;
      case FrameType::kGroundTruth: {
        v1::RecordingGroundTruth truth;
        if (s = once(have_truth); s.ok()) s = parse(truth);
        if (s.ok()) out.ground_truth_json = truth.json();
        break;
      }
      case FrameType::kEnd: {
        if (length != kEndPayloadBytes)
          return loss(where + ": payload is " + std::to_string(length) + " bytes, expected " +
                      std::to_string(kEndPayloadBytes));
        const uint32_t frames = GetU32(payload);
        const uint32_t file_crc = GetU32(payload + 4);
        const uint64_t offset = GetU64(payload + 8);
        if (frames != k)
          return loss(where + " counts " + std::to_string(frames) +
                      " frames before it, the file has " + std::to_string(k));
        if (offset != pos)
          return loss(where + " says it starts at byte " + std::to_string(offset) +
                      ", it starts at " + std::to_string(pos));
        const uint32_t computed_file = Crc32c(data, pos);
        if (file_crc != computed_file)
          return loss("file checksum mismatch: end frame stores " + Hex32(file_crc) +
                      ", the bytes before it give " + Hex32(computed_file));
        const size_t after = pos + kFrameHeaderBytes + length + kCrcBytes;
        if (after != size) return loss(std::to_string(size - after) + " bytes after the end frame");
        inf.file_crc = file_crc;
        if (!have_scan && !out.has_raw) return loss("no scan and no raw telegrams frame");
        return out;
      }
      default:
        break;  // a frame type added later in this format version: skipped (checksum checked)
    }
    if (!s.ok()) return s;
    pos += kFrameHeaderBytes + length + kCrcBytes;
    last = tname;
    ++k;
  }
}

Expected<CycleRecord> ReadRecording(const std::string& path, RecordingInfo* info) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) return NotFound(path + ": no such file");
    return InvalidArgument(path + ": cannot open: " + std::strerror(err));
  }
  struct stat st {};
  std::string bytes;
  if (::fstat(fd, &st) == 0 && st.st_size > 0) bytes.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return DataLoss(path + ": read failed: " + std::strerror(err));
    }
    if (n == 0) break;
    bytes.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return ParseRecording(bytes, path, info);
}

Expected<Scan> ScanOf(const CycleRecord& cycle) {
  if (cycle.scan.rows() * cycle.scan.cols() == 0) {
    if (cycle.native_scan) return *cycle.native_scan;
    return InvalidArgument("the recording holds no decoded scan");
  }
  return wire::ScanFromProto(cycle.scan, {50'000'000}, "recording.scan");
}

namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

Expected<std::vector<std::string>> ListRecordings(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) return NotFound(dir + ": cannot list: " + ec.message());
  struct Entry {
    int64_t mtime_ns;
    std::string path;
  };
  std::vector<Entry> entries;
  for (const fs::directory_entry& e : it) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name[0] == '.' || !EndsWith(name, kRecordingSuffix)) continue;
    struct stat st {};
    if (::stat(e.path().c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;  // raced away
    entries.push_back({static_cast<int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec,
                       e.path().string()});
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.mtime_ns != b.mtime_ns ? a.mtime_ns < b.mtime_ns : a.path < b.path;
  });
  std::vector<std::string> out;
  out.reserve(entries.size());
  for (Entry& e : entries) out.push_back(std::move(e.path));
  return out;
}

Expected<std::vector<std::string>> CleanTempFiles(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) return NotFound(dir + ": cannot list: " + ec.message());
  std::vector<std::string> removed;
  for (const fs::directory_entry& e : it) {
    const std::string name = e.path().filename().string();
    if (name.size() > 1 && name[0] == '.' &&
        EndsWith(name, std::string(kRecordingSuffix) + ".tmp")) {
      if (::unlink(e.path().c_str()) != 0 && errno != ENOENT)
        return IoError(e.path().string() + ": cannot remove", errno);
      removed.push_back(e.path().string());
    }
  }
  std::sort(removed.begin(), removed.end());
  return removed;
}

std::string RecordingFileName(int64_t unix_us, uint64_t sequence) {
  const time_t secs = static_cast<time_t>(unix_us / 1'000'000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d%02d%02dT%02d%02d%02d.%06lldZ-%06llu%s", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<long long>(unix_us % 1'000'000),
                static_cast<unsigned long long>(sequence), kRecordingSuffix);
  return buf;
}

}  // namespace stevedore::record
