// PCD reading and writing
// (https://pcl.readthedocs.io/projects/tutorials/en/master/pcd_file_format.html).
//
// Reading: one read of the whole file, header lines until DATA, then
//  - ascii: one point a line, values in FIELDS/COUNT order;
//  - binary: point-major, little-endian records of sum(SIZE * COUNT) bytes;
//  - binary_compressed: uint32 compressed size, uint32 uncompressed size, LZF data that
//    decompresses to the field-major layout (all values of field 1, then field 2, ...).
// Binary values go through one typed loop per used field (io_detail::CopyColumn).
//
// Conventions:
//  - rgb / rgba: a 4-byte field (TYPE F, U or I: the bits are what counts) holding 0x??RRGGBB;
//    the top byte (alpha) is ignored. In ascii a TYPE F value is the float whose bits are the
//    packed colour (PCL's convention), a TYPE U/I value the integer itself.
//  - WritePcd writes `rgb` as SIZE 4 TYPE U with 0xFFRRGGBB (alpha 255), exactly what PCL's
//    own writer emits for PointXYZRGB, so ascii files hold an exact integer and not a float
//    bit pattern that a reader could round.
//  - intensity: the raw value of an `intensity` field of any numeric type, as float.
//  - label: any integer type, 0..2^32-1.
//  - frame_id travels in a `# stevedore_frame ID` comment line; VIEWPOINT is read and ignored,
//    written as the identity. Scan profiles and statuses other than valid/invalid are not
//    stored in PCD files.

#include <algorithm>
#include <bit>
#include <cassert>
#include <climits>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vision/io/io_detail.hpp"
#include "vision/io/lzf.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore {
namespace {

using io_detail::IsSpace;
using io_detail::ParseInt;
using io_detail::Quote;
using io_detail::ScalarType;
using io_detail::SplitWords;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr uint64_t kMaxLzfRatio = 88;  // a 3-byte LZF back reference yields at most 264 bytes

enum class DataFormat { kAscii, kBinary, kBinaryCompressed };

struct PcdField {
  std::string name;
  char type_letter = 'F';
  size_t size = 4;
  size_t count = 1;
  ScalarType type = ScalarType::kF32;
  /// Byte offset within a binary record; in binary_compressed data the field's block starts
  /// at offset x points (field-major layout).
  size_t offset = 0;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  uint64_t width = 0, height = 1, points = 0;
  DataFormat format = DataFormat::kAscii;
  size_t point_bytes = 0;
  size_t data_offset = 0;
  int data_line = 0;
  std::string frame_id;
};

std::optional<ScalarType> ToScalarType(char letter, size_t size) {
  if (letter == 'F' && size == 4) return ScalarType::kF32;
  if (letter == 'F' && size == 8) return ScalarType::kF64;
  if (letter == 'I' || letter == 'U') {
    const bool u = letter == 'U';
    switch (size) {
      case 1:
        return u ? ScalarType::kU8 : ScalarType::kI8;
      case 2:
        return u ? ScalarType::kU16 : ScalarType::kI16;
      case 4:
        return u ? ScalarType::kU32 : ScalarType::kI32;
      case 8:
        return u ? ScalarType::kU64 : ScalarType::kI64;
      default:
        break;
    }
  }
  return std::nullopt;
}

Expected<PcdHeader> ParseHeader(std::span<const uint8_t> bytes,
                                const std::string& name,
                                const ScanReadOptions& options) {
  PcdHeader header;
  const auto* text = reinterpret_cast<const char*>(bytes.data());
  size_t pos = 0;
  int line_no = 0;
  std::vector<std::string_view> sizes, types, counts;
  bool have_fields = false, have_width = false, have_height = false, have_points = false,
       have_data = false, have_keyword = false;
  auto error = [&](const std::string& what) {
    return InvalidArgument(name + ": line " + std::to_string(line_no) + ": " + what);
  };
  while (!have_data) {
    if (pos >= bytes.size())
      return InvalidArgument(
          name + (have_keyword ? ": header has no DATA line" : ": not a PCD file (empty header)"));
    const auto* nl = static_cast<const char*>(std::memchr(text + pos, '\n', bytes.size() - pos));
    const size_t end = nl ? static_cast<size_t>(nl - text) : bytes.size();
    std::string_view line(text + pos, end - pos);
    pos = nl ? end + 1 : end;
    ++line_no;
    const auto words = SplitWords(line);
    if (words.empty()) continue;
    if (words[0].front() == '#') {
      if (words.size() >= 3 && words[0] == "#" && words[1] == "stevedore_frame") {
        std::string_view id = line.substr(line.find("stevedore_frame") + 15);
        while (!id.empty() && IsSpace(static_cast<uint8_t>(id.front()))) id.remove_prefix(1);
        while (!id.empty() && IsSpace(static_cast<uint8_t>(id.back()))) id.remove_suffix(1);
        header.frame_id = std::string(id);
      }
      continue;
    }
    const std::string_view key = words[0];
    const std::vector<std::string_view> args(words.begin() + 1, words.end());
    auto once = [&](bool& seen) -> Status {
      if (seen) return error("second " + std::string(key) + " line");
      seen = true;
      return {};
    };
    auto one_number = [&](uint64_t* out) -> Status {
      if (args.size() != 1 || !ParseInt(args[0], out))
        return error(std::string(key) + " needs one non-negative integer, got " + Quote(line));
      return {};
    };
    Status s;
    if (key == "VERSION") {
      // 0.5 .. 0.7 and ".7" style values; the layout this reader supports is the same.
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (!(s = once(have_fields)).ok()) return s;
      if (args.empty()) return error("FIELDS lists no field");
      for (auto a : args) header.fields.push_back(PcdField{std::string(a)});
    } else if (key == "SIZE") {
      if (!sizes.empty()) return error("second SIZE line");
      sizes = args;
      if (sizes.empty()) return error("SIZE lists nothing");
    } else if (key == "TYPE") {
      if (!types.empty()) return error("second TYPE line");
      types = args;
      if (types.empty()) return error("TYPE lists nothing");
    } else if (key == "COUNT") {
      if (!counts.empty()) return error("second COUNT line");
      counts = args;
      if (counts.empty()) return error("COUNT lists nothing");
    } else if (key == "WIDTH") {
      if (!(s = once(have_width)).ok() || !(s = one_number(&header.width)).ok()) return s;
    } else if (key == "HEIGHT") {
      if (!(s = once(have_height)).ok() || !(s = one_number(&header.height)).ok()) return s;
    } else if (key == "POINTS") {
      if (!(s = once(have_points)).ok() || !(s = one_number(&header.points)).ok()) return s;
    } else if (key == "VIEWPOINT") {
      if (args.size() != 7) return error("VIEWPOINT needs 7 numbers, got " + Quote(line));
    } else if (key == "DATA") {
      if (args.size() != 1) return error("malformed DATA line " + Quote(line));
      if (args[0] == "ascii")
        header.format = DataFormat::kAscii;
      else if (args[0] == "binary")
        header.format = DataFormat::kBinary;
      else if (args[0] == "binary_compressed")
        header.format = DataFormat::kBinaryCompressed;
      else
        return error("unknown DATA format " + Quote(args[0]) +
                     ", expected ascii, binary or binary_compressed");
      have_data = true;
      header.data_offset = pos;
      header.data_line = line_no + 1;
    } else {
      return InvalidArgument(name + ": line " + std::to_string(line_no) +
                             (have_keyword ? ": unknown header line " : ": not a PCD file: ") +
                             Quote(line));
    }
    have_keyword = true;
  }
  const std::string at = name + ": header: ";
  if (!have_fields) return InvalidArgument(at + "no FIELDS line");
  const size_t nf = header.fields.size();
  if (sizes.size() != nf || types.size() != nf || (!counts.empty() && counts.size() != nf))
    return InvalidArgument(at + std::to_string(nf) + " FIELDS but " + std::to_string(sizes.size()) +
                           " SIZE, " + std::to_string(types.size()) + " TYPE and " +
                           std::to_string(counts.empty() ? nf : counts.size()) + " COUNT entries");
  if (!have_width) return InvalidArgument(at + "no WIDTH line");
  size_t offset = 0;
  for (size_t f = 0; f < nf; ++f) {
    PcdField& field = header.fields[f];
    uint64_t size = 0, count = 1;
    if (!ParseInt(sizes[f], &size) || types[f].size() != 1 ||
        (!counts.empty() && (!ParseInt(counts[f], &count) || count < 1 || count > 1'000'000)))
      return InvalidArgument(at + "field " + Quote(field.name) + " has malformed SIZE " +
                             Quote(sizes[f]) + ", TYPE " + Quote(types[f]) +
                             (counts.empty() ? "" : " or COUNT " + Quote(counts[f])));
    field.type_letter = types[f][0];
    field.size = size;
    field.count = count;
    const auto type = ToScalarType(field.type_letter, field.size);
    if (!type)
      return InvalidArgument(at + "field " + Quote(field.name) + " has unsupported TYPE " +
                             Quote(types[f]) + " with SIZE " + std::to_string(size));
    field.type = *type;
    field.offset = offset;
    offset += field.size * field.count;
  }
  header.point_bytes = offset;
  if (header.width > options.max_points || header.height > options.max_points ||
      (header.height != 0 && header.width > options.max_points / header.height))
    return InvalidArgument(at + "WIDTH " + std::to_string(header.width) + " x HEIGHT " +
                           std::to_string(header.height) + " exceeds the limit of " +
                           std::to_string(options.max_points) + " points");
  const uint64_t n = header.width * header.height;
  if (!have_points) header.points = n;
  if (header.points != n)
    return InvalidArgument(at + "POINTS " + std::to_string(header.points) + " != WIDTH " +
                           std::to_string(header.width) + " x HEIGHT " +
                           std::to_string(header.height));
  if (n == 0) return InvalidArgument(at + "declares 0 points");
  return header;
}

// Where the used fields' values go.
enum class Sink { kFloat, kRgb, kInt64 };

struct Target {
  int field = -1;
  Sink sink = Sink::kFloat;
  void* data = nullptr;
  size_t stride = 1;  ///< in elements of the sink type

  void Store(size_t i, double v, char letter) const {
    switch (sink) {
      case Sink::kFloat:
        static_cast<float*>(data)[i * stride] = io_detail::SaturateToFloat(v);
        break;
      case Sink::kRgb:
        static_cast<uint32_t*>(data)[i * stride] =
            letter == 'F' ? std::bit_cast<uint32_t>(static_cast<float>(v))
                          : static_cast<uint32_t>(static_cast<int64_t>(v));
        break;
      case Sink::kInt64:
        static_cast<int64_t*>(data)[i * stride] = static_cast<int64_t>(v);
        break;
    }
  }
};

void CopyBinary(
    const PcdField& field, const Target& t, const uint8_t* src, size_t src_stride, size_t n) {
  const bool swap = std::endian::native != std::endian::little;
  switch (t.sink) {
    case Sink::kFloat:
      if (field.type == ScalarType::kF64) {
        for (size_t i = 0; i < n; ++i, src += src_stride)
          t.Store(i, io_detail::LoadScalar<double>(src, swap), 'F');
      } else {
        io_detail::CopyColumn(field.type, swap, src, src_stride, n, static_cast<float*>(t.data),
                              t.stride);
      }
      break;
    case Sink::kRgb:  // the 4 bytes, whatever TYPE says
      io_detail::CopyColumn(ScalarType::kU32, swap, src, src_stride, n,
                            static_cast<uint32_t*>(t.data), t.stride);
      break;
    case Sink::kInt64:
      io_detail::CopyColumn(field.type, swap, src, src_stride, n, static_cast<int64_t*>(t.data),
                            t.stride);
      break;
  }
}

Status ReadAscii(std::span<const uint8_t> bytes,
                 const PcdHeader& header,
                 const std::vector<Target>& targets,
                 const std::string& name) {
  std::vector<const Target*> of(header.fields.size(), nullptr);
  for (const auto& t : targets) of[t.field] = &t;
  size_t values_per_point = 0;
  for (const auto& f : header.fields) values_per_point += f.count;
  const auto* text = reinterpret_cast<const char*>(bytes.data());
  size_t pos = header.data_offset;
  int line_no = header.data_line - 1;
  const size_t n = header.points;
  size_t i = 0;
  std::vector<std::string_view> words;
  while (pos < bytes.size()) {
    const auto* nl = static_cast<const char*>(std::memchr(text + pos, '\n', bytes.size() - pos));
    const size_t end = nl ? static_cast<size_t>(nl - text) : bytes.size();
    std::string_view line(text + pos, end - pos);
    pos = nl ? end + 1 : end;
    ++line_no;
    words = SplitWords(line);
    if (words.empty()) continue;
    const std::string where = name + ": line " + std::to_string(line_no) + ": ";
    if (i == n)
      return InvalidArgument(where + "unexpected data after the " + std::to_string(n) +
                             " points of the header: " + Quote(line));
    if (words.size() != values_per_point)
      return InvalidArgument(where + "point " + std::to_string(i) + " has " +
                             std::to_string(words.size()) + " values, the header declares " +
                             std::to_string(values_per_point));
    size_t w = 0;
    for (size_t f = 0; f < header.fields.size(); ++f) {
      const PcdField& field = header.fields[f];
      for (size_t k = 0; k < field.count; ++k, ++w) {
        double v = 0;
        if (!io_detail::ParseToken(words[w], field.type, &v))
          return InvalidArgument(where + "point " + std::to_string(i) + " field " +
                                 Quote(field.name) + ": " + Quote(words[w]) +
                                 " is not a valid value of TYPE " + field.type_letter + " SIZE " +
                                 std::to_string(field.size));
        if (of[f]) of[f]->Store(i, v, field.type_letter);
      }
    }
    ++i;
  }
  if (i != n)
    return DataLoss(name + ": line " + std::to_string(line_no) + ": data ends after " +
                    std::to_string(i) + " of the " + std::to_string(n) +
                    " points declared by the header (truncated file)");
  return {};
}

// PCL before 1.8 stretched binary files to (page size + data size) bytes, so files written by
// it (the mOSD data set among them) end in up to 4 KiB of zeros after the data. Zeros are
// accepted there; anything else after the data is an error.
Status CheckPadding(std::span<const uint8_t> rest, const std::string& name) {
  if (std::any_of(rest.begin(), rest.end(), [](uint8_t b) { return b != 0; }))
    return InvalidArgument(name + ": " + std::to_string(rest.size()) +
                           " bytes of unexpected data after the last point");
  return {};
}

Status ReadBinary(std::span<const uint8_t> bytes,
                  const PcdHeader& header,
                  const std::vector<Target>& targets,
                  const std::string& name) {
  const size_t n = header.points;
  const size_t left = bytes.size() - header.data_offset;
  if (n > left / header.point_bytes)
    return DataLoss(name + ": header declares " + std::to_string(n) + " points of " +
                    std::to_string(header.point_bytes) + " bytes, data ends after point " +
                    std::to_string(left / header.point_bytes) + " (truncated file)");
  if (Status s = CheckPadding(bytes.subspan(header.data_offset + n * header.point_bytes), name);
      !s.ok())
    return s;
  const uint8_t* base = bytes.data() + header.data_offset;
  for (const auto& t : targets) {
    const PcdField& field = header.fields[t.field];
    CopyBinary(field, t, base + field.offset, header.point_bytes, n);
  }
  return {};
}

struct CompressedSizes {
  uint32_t compressed = 0;
  uint32_t uncompressed = 0;
};

/// The binary_compressed size prefix, checked against the header and the file before anything
/// is allocated: a small file cannot make us allocate much (LZF expands at most 88 times).
Expected<CompressedSizes> CheckCompressed(std::span<const uint8_t> bytes,
                                          const PcdHeader& header,
                                          const std::string& name) {
  const size_t n = header.points;
  const size_t left = bytes.size() - header.data_offset;
  if (left < 8)
    return DataLoss(name + ": binary_compressed data ends inside its 8-byte size prefix");
  const bool swap = std::endian::native != std::endian::little;
  const uint8_t* p = bytes.data() + header.data_offset;
  CompressedSizes sizes;
  sizes.compressed = io_detail::LoadScalar<uint32_t>(p, swap);
  sizes.uncompressed = io_detail::LoadScalar<uint32_t>(p + 4, swap);
  if (sizes.compressed > left - 8)
    return DataLoss(name + ": compressed block of " + std::to_string(sizes.compressed) +
                    " bytes, only " + std::to_string(left - 8) + " follow (truncated file)");
  if (Status s = CheckPadding(bytes.subspan(header.data_offset + 8 + sizes.compressed), name);
      !s.ok())
    return s;
  // n * point_bytes must fit the uint32 size field (checked by division: no overflow).
  if (n > UINT32_MAX / header.point_bytes ||
      sizes.uncompressed != static_cast<uint64_t>(n) * header.point_bytes)
    return DataLoss(name + ": uncompressed size " + std::to_string(sizes.uncompressed) +
                    " bytes does not match " + std::to_string(n) + " points x " +
                    std::to_string(header.point_bytes) + " bytes");
  if (static_cast<uint64_t>(sizes.uncompressed) >
      static_cast<uint64_t>(sizes.compressed) * kMaxLzfRatio)
    return DataLoss(name + ": " + std::to_string(sizes.compressed) +
                    " compressed bytes cannot hold " + std::to_string(sizes.uncompressed) +
                    " bytes of LZF data");
  return sizes;
}

Status ReadCompressed(std::span<const uint8_t> bytes,
                      const PcdHeader& header,
                      const std::vector<Target>& targets,
                      const std::string& name) {
  auto sizes = CheckCompressed(bytes, header, name);
  if (!sizes.ok()) return sizes.status();
  const size_t n = header.points;
  std::vector<uint8_t> raw(sizes->uncompressed);
  const uint8_t* payload = bytes.data() + header.data_offset + 8;
  if (Status s = LzfDecompress({payload, sizes->compressed}, raw); !s.ok())
    return Status(s.code(), name + ": " + s.message());
  for (const auto& t : targets) {
    const PcdField& field = header.fields[t.field];
    CopyBinary(field, t, raw.data() + field.offset * n, field.size * field.count, n);
  }
  return {};
}

}  // namespace

Expected<Scan> ParsePcd(std::span<const uint8_t> bytes,
                        const std::string& name,
                        const ScanReadOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return Status(s.code(), name + ": " + s.message());
  auto parsed = ParseHeader(bytes, name, options);
  if (!parsed.ok()) return parsed.status();
  const PcdHeader& header = *parsed;

  auto find = [&](std::string_view field) {
    for (size_t f = 0; f < header.fields.size(); ++f)
      if (header.fields[f].name == field) return static_cast<int>(f);
    return -1;
  };
  const int x = find("x"), y = find("y"), z = find("z"), intensity = find("intensity"),
            label = find("label");
  int rgb = find("rgb");
  if (rgb < 0) rgb = find("rgba");
  if (x < 0 || y < 0 || z < 0)
    return InvalidArgument(name + ": header: FIELDS lack " +
                           std::string(x < 0 ? "x" : (y < 0 ? "y" : "z")));
  for (int f : {x, y, z, intensity, rgb, label}) {
    if (f < 0) continue;
    const PcdField& field = header.fields[f];
    if (field.count != 1)
      return InvalidArgument(name + ": header: field " + Quote(field.name) + " has COUNT " +
                             std::to_string(field.count) + ", expected 1");
  }
  if (rgb >= 0 && header.fields[rgb].size != 4)
    return InvalidArgument(name + ": header: field " + Quote(header.fields[rgb].name) +
                           " has SIZE " + std::to_string(header.fields[rgb].size) +
                           ", a packed colour needs 4");
  if (label >= 0 && !io_detail::IsIntegerType(header.fields[label].type))
    return InvalidArgument(name + ": header: field 'label' must have TYPE U or I");

  const size_t n = header.points;
  const size_t left = bytes.size() - header.data_offset;
  // Room checks before allocating.
  if (header.format == DataFormat::kBinary && n > left / header.point_bytes)
    return DataLoss(name + ": header declares " + std::to_string(n) + " points of " +
                    std::to_string(header.point_bytes) + " bytes, data ends after point " +
                    std::to_string(left / header.point_bytes) + " (truncated file)");
  // Ascii: a point takes at least 2 bytes ("v\n"); the exact check is in ReadAscii, with the
  // line number. This bound only keeps a small file from making us allocate a lot.
  if (header.format == DataFormat::kAscii && n > left / 2 + 1)
    return DataLoss(name + ": header declares " + std::to_string(n) + " points, only " +
                    std::to_string(left) + " bytes of data follow (truncated file)");
  if (header.format == DataFormat::kBinaryCompressed) {
    if (auto sizes = CheckCompressed(bytes, header, name); !sizes.ok()) return sizes.status();
  }

  Scan scan;
  scan.points->points.resize(n);
  scan.points->width = static_cast<uint32_t>(header.width);
  scan.points->height = static_cast<uint32_t>(header.height);
  if (!header.frame_id.empty()) scan.frame_id = header.frame_id;
  std::vector<uint32_t> packed;
  std::vector<int64_t> labels;
  std::vector<Target> targets;
  float* base = scan.points->points.data()->data;
  constexpr size_t kStride = sizeof(pcl::PointXYZ) / sizeof(float);
  targets.push_back({x, Sink::kFloat, base + 0, kStride});
  targets.push_back({y, Sink::kFloat, base + 1, kStride});
  targets.push_back({z, Sink::kFloat, base + 2, kStride});
  if (intensity >= 0) {
    scan.intensity.resize(n);
    targets.push_back({intensity, Sink::kFloat, scan.intensity.data(), 1});
  }
  if (rgb >= 0) {
    packed.resize(n);
    targets.push_back({rgb, Sink::kRgb, packed.data(), 1});
  }
  if (label >= 0) {
    labels.resize(n);
    targets.push_back({label, Sink::kInt64, labels.data(), 1});
  }
  Status read;
  switch (header.format) {
    case DataFormat::kAscii:
      read = ReadAscii(bytes, header, targets, name);
      break;
    case DataFormat::kBinary:
      read = ReadBinary(bytes, header, targets, name);
      break;
    case DataFormat::kBinaryCompressed:
      read = ReadCompressed(bytes, header, targets, name);
      break;
  }
  if (!read.ok()) return read;

  const ReturnStatus invalid = scan.IsOrganised() ? ReturnStatus::kNoEcho : ReturnStatus::kInvalid;
  if (io_detail::ClassifyPoints(scan, invalid) == 0)
    return InvalidArgument(name + ": no valid points (all " + std::to_string(n) +
                           " points have non-finite coordinates)");
  if (rgb >= 0) {
    scan.rgb.resize(n);
    for (size_t i = 0; i < n; ++i)
      scan.rgb[i] = Rgb{static_cast<uint8_t>(packed[i] >> 16), static_cast<uint8_t>(packed[i] >> 8),
                        static_cast<uint8_t>(packed[i])};
  }
  if (label >= 0) {
    scan.label.resize(n);
    for (size_t i = 0; i < n; ++i) {
      if (labels[i] < 0 || labels[i] > static_cast<int64_t>(UINT32_MAX))
        return InvalidArgument(name + ": point " + std::to_string(i) + ": label " +
                               std::to_string(labels[i]) + " outside 0.." +
                               std::to_string(UINT32_MAX));
      scan.label[i] = static_cast<uint32_t>(labels[i]);
    }
  }
  assert(scan.Validate().ok() && "the reader built an inconsistent scan");
  return scan;
}

Expected<Scan> ReadPcd(const std::string& path, const ScanReadOptions& options) {
  auto bytes = io_detail::ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  return ParsePcd(*bytes, path, options);
}

Status WritePcd(const Scan& scan, const std::string& path, PcdFormat format) {
  if (Status s = scan.Validate(); !s.ok())
    return InvalidArgument(path + ": cannot write an inconsistent scan: " + s.message());
  if (scan.CountValid() == 0)
    return InvalidArgument(path + ": scan has no valid points; readers reject such a file");
  for (char c : scan.frame_id)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return InvalidArgument(path + ": frame_id " + Quote(scan.frame_id) +
                             " contains a control character");
  const size_t n = scan.size();
  const bool has_i = scan.HasIntensity(), has_rgb = scan.HasRgb(), has_label = scan.HasLabel();
  std::string head = "# .PCD v0.7 - Point Cloud Data file format\n";
  if (!scan.frame_id.empty()) head += "# stevedore_frame " + scan.frame_id + "\n";
  head += "VERSION 0.7\nFIELDS x y z";
  std::string sizes = "SIZE 4 4 4", types = "TYPE F F F", counts = "COUNT 1 1 1";
  auto add = [&](const char* field, char type) {
    head += std::string(" ") + field;
    sizes += " 4";
    types += std::string(" ") + type;
    counts += " 1";
  };
  if (has_i) add("intensity", 'F');
  if (has_rgb) add("rgb", 'U');
  if (has_label) add("label", 'U');
  head += "\n" + sizes + "\n" + types + "\n" + counts + "\nWIDTH " + std::to_string(scan.cols()) +
          "\nHEIGHT " + std::to_string(scan.rows()) + "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
          std::to_string(n) + "\nDATA " +
          (format == PcdFormat::kAscii    ? "ascii"
           : format == PcdFormat::kBinary ? "binary"
                                          : "binary_compressed") +
          "\n";

  const auto& pts = scan.points->points;
  auto coord = [&](size_t i, int axis) { return scan.IsValid(i) ? pts[i].data[axis] : kNaN; };
  auto value_i = [&](size_t i) { return scan.IsValid(i) ? scan.intensity[i] : 0.0f; };
  auto value_rgb = [&](size_t i) {
    const Rgb c = scan.rgb[i];
    return 0xFF000000u | (static_cast<uint32_t>(c.r) << 16) | (static_cast<uint32_t>(c.g) << 8) |
           c.b;
  };
  std::vector<uint8_t> out(head.begin(), head.end());
  const bool swap = std::endian::native != std::endian::little;
  if (format == PcdFormat::kAscii) {
    std::string text;
    text.reserve(1 << 17);
    for (size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) {
        if (a) text += ' ';
        io_detail::AppendNumber(text, coord(i, a));
      }
      if (has_i) {
        text += ' ';
        io_detail::AppendNumber(text, value_i(i));
      }
      if (has_rgb) {
        text += ' ';
        io_detail::AppendNumber(text, value_rgb(i));
      }
      if (has_label) {
        text += ' ';
        io_detail::AppendNumber(text, scan.label[i]);
      }
      text += '\n';
      if (text.size() > (1 << 16)) {
        out.insert(out.end(), text.begin(), text.end());
        text.clear();
      }
    }
    out.insert(out.end(), text.begin(), text.end());
  } else if (format == PcdFormat::kBinary) {
    const size_t point_bytes = 12 + (has_i ? 4 : 0) + (has_rgb ? 4 : 0) + (has_label ? 4 : 0);
    out.reserve(out.size() + n * point_bytes);
    for (size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) io_detail::AppendScalar(out, coord(i, a), swap);
      if (has_i) io_detail::AppendScalar(out, value_i(i), swap);
      if (has_rgb) io_detail::AppendScalar(out, value_rgb(i), swap);
      if (has_label) io_detail::AppendScalar(out, scan.label[i], swap);
    }
  } else {
    // Field-major: all x, then all y, ..., then LZF.
    std::vector<uint8_t> raw;
    const size_t fields = 3 + (has_i ? 1 : 0) + (has_rgb ? 1 : 0) + (has_label ? 1 : 0);
    raw.reserve(n * 4 * fields);
    for (int a = 0; a < 3; ++a)
      for (size_t i = 0; i < n; ++i) io_detail::AppendScalar(raw, coord(i, a), swap);
    if (has_i)
      for (size_t i = 0; i < n; ++i) io_detail::AppendScalar(raw, value_i(i), swap);
    if (has_rgb)
      for (size_t i = 0; i < n; ++i) io_detail::AppendScalar(raw, value_rgb(i), swap);
    if (has_label)
      for (size_t i = 0; i < n; ++i) io_detail::AppendScalar(raw, scan.label[i], swap);
    if (raw.size() > UINT32_MAX)
      return OutOfRange(path + ": " + std::to_string(raw.size()) +
                        " bytes of point data exceed the 4 GiB binary_compressed limit");
    const std::vector<uint8_t> packed = LzfCompress(raw);
    if (packed.size() > UINT32_MAX)
      return OutOfRange(path + ": compressed data exceeds the 4 GiB binary_compressed limit");
    io_detail::AppendScalar(out, static_cast<uint32_t>(packed.size()), swap);
    io_detail::AppendScalar(out, static_cast<uint32_t>(raw.size()), swap);
    out.insert(out.end(), packed.begin(), packed.end());
  }
  return io_detail::WriteFileAtomic(path, out);
}

}  // namespace stevedore
