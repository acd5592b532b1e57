// PLY reading and writing (http://paulbourke.net/dataformats/ply/).
//
// Reading: the file is loaded with one read, the header parsed into element and property
// descriptions, then every element is walked in file order. Vertex values reach the Scan by
// one of four paths:
//  - unorganised, binary without list properties: one typed loop per used property straight
//    into the cloud's point layout and the attribute vectors (io_detail::CopyColumn);
//  - organised, binary without list properties, in the layout WritePly writes (float x, y, z
//    [, float intensity], int row, col; native byte order; no colour, no label): plain typed
//    loads in place from the file buffer (NativeVertices + BuildOrganised), no staging;
//  - organised, binary without list properties, any other layout or byte order: read in place
//    through one loader per field (DirectVertices + BuildOrganised), no staging;
//  - anything else (ascii, list properties): entry by entry through doubles into columns,
//    then the same assembly (StagedVertices + BuildOrganised for organised files).
// All four give the same Scan for the same values. The round-trip tests run in every format
// (binary little- and big-endian, ascii), which takes the native, direct and staged paths.
//
// Conventions (documented in scan_io.hpp for users, here for maintainers):
//  - intensity is the raw value of the first property named intensity, scalar_intensity,
//    reflectance, remission or rssi (in that order of preference), as float, not rescaled;
//  - red/green/blue: integer types are clamped to 0..255; floating-point colour is 0..1 if every
//    colour value in the file is <= 1, else 0..255 (clamped, rounded to nearest). A file whose
//    float colours are all <= 1 on a 0..255 scale (an almost black image) is misread as 0..1;
//  - profile times are written as PLY `double` holding integer microseconds, exact for
//    |t| <= 2^53 us (285 years); WritePly refuses larger values rather than round them;
//  - frame_id travels in a `comment stevedore_frame ID` line.

#include <algorithm>
#include <bit>
#include <cassert>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vision/io/io_detail.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore {
namespace {

using io_detail::IsSpace;
using io_detail::ParseInt;
using io_detail::Quote;
using io_detail::ScalarType;
using io_detail::SplitWords;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int64_t kMaxExactInt = int64_t{1} << 53;  // largest exact integer of a double

enum class Encoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kF32;  ///< value type; item type of a list
  bool is_list = false;
  ScalarType count_type = ScalarType::kU8;  ///< lists only
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
  int line = 0;  ///< header line that declares it

  bool HasLists() const {
    return std::any_of(properties.begin(), properties.end(), [](auto& p) { return p.is_list; });
  }
  /// Bytes of one binary entry without lists; lower bound of an entry with lists.
  size_t MinEntryBytes() const {
    size_t n = 0;
    for (const auto& p : properties) n += io_detail::ScalarSize(p.is_list ? p.count_type : p.type);
    return n;
  }
  int Find(std::string_view property) const {
    for (size_t i = 0; i < properties.size(); ++i)
      if (properties[i].name == property) return static_cast<int>(i);
    return -1;
  }
};

struct PlyHeader {
  Encoding encoding = Encoding::kAscii;
  std::vector<PlyElement> elements;
  std::optional<std::pair<int64_t, int64_t>> grid;  ///< rows, cols of `comment stevedore_grid`
  int grid_line = 0;
  std::string frame_id;
  size_t data_offset = 0;  ///< first byte after end_header's newline
  int data_line = 0;       ///< line number of the first data line
};

std::optional<ScalarType> ParsePlyType(std::string_view name) {
  if (name == "char" || name == "int8") return ScalarType::kI8;
  if (name == "uchar" || name == "uint8") return ScalarType::kU8;
  if (name == "short" || name == "int16") return ScalarType::kI16;
  if (name == "ushort" || name == "uint16") return ScalarType::kU16;
  if (name == "int" || name == "int32") return ScalarType::kI32;
  if (name == "uint" || name == "uint32") return ScalarType::kU32;
  if (name == "float" || name == "float32") return ScalarType::kF32;
  if (name == "double" || name == "float64") return ScalarType::kF64;
  return std::nullopt;
}

Expected<PlyHeader> ParseHeader(std::span<const uint8_t> bytes, const std::string& name) {
  PlyHeader header;
  const auto* text = reinterpret_cast<const char*>(bytes.data());
  size_t pos = 0;
  int line_no = 0;
  bool have_format = false;
  auto error = [&](const std::string& what) {
    return InvalidArgument(name + ": line " + std::to_string(line_no) + ": " + what);
  };
  while (true) {
    const auto* nl =
        pos < bytes.size()
            ? static_cast<const char*>(std::memchr(text + pos, '\n', bytes.size() - pos))
            : nullptr;
    if (nl == nullptr) {
      if (line_no == 0) return InvalidArgument(name + ": not a PLY file (no 'ply' line)");
      return InvalidArgument(name + ": header has no end_header line (file ends at line " +
                             std::to_string(line_no + 1) + ")");
    }
    std::string_view line(text + pos, static_cast<size_t>(nl - (text + pos)));
    pos = static_cast<size_t>(nl - text) + 1;
    ++line_no;
    const auto words = SplitWords(line);
    if (line_no == 1) {
      if (words.size() != 1 || words[0] != "ply")
        return InvalidArgument(name + ": not a PLY file (first line is " + Quote(line) +
                               ", expected 'ply')");
      continue;
    }
    if (words.empty()) continue;
    const std::string_view key = words[0];
    if (key == "end_header") {
      header.data_offset = pos;
      header.data_line = line_no + 1;
      break;
    }
    if (key == "comment") {
      if (words.size() >= 2 && words[1] == "stevedore_grid") {
        int64_t rows = 0, cols = 0;
        if (words.size() != 4 || !ParseInt(words[2], &rows) || !ParseInt(words[3], &cols) ||
            rows < 1 || cols < 1)
          return error("malformed " + Quote(line) +
                       ", expected 'comment stevedore_grid ROWS COLS'"
                       " with ROWS, COLS >= 1");
        header.grid = {rows, cols};
        header.grid_line = line_no;
      } else if (words.size() >= 3 && words[1] == "stevedore_frame") {
        const size_t at = line.find("stevedore_frame") + std::string_view("stevedore_frame").size();
        std::string_view id = line.substr(at);
        while (!id.empty() && IsSpace(static_cast<uint8_t>(id.front()))) id.remove_prefix(1);
        while (!id.empty() && IsSpace(static_cast<uint8_t>(id.back()))) id.remove_suffix(1);
        header.frame_id = std::string(id);
      }
      continue;
    }
    if (key == "obj_info") continue;
    if (key == "format") {
      if (have_format) return error("second format line");
      if (words.size() != 3) return error("malformed format line " + Quote(line));
      if (words[1] == "ascii")
        header.encoding = Encoding::kAscii;
      else if (words[1] == "binary_little_endian")
        header.encoding = Encoding::kBinaryLittleEndian;
      else if (words[1] == "binary_big_endian")
        header.encoding = Encoding::kBinaryBigEndian;
      else
        return error("unknown format " + Quote(words[1]) +
                     ", expected ascii, binary_little_endian or binary_big_endian");
      have_format = true;
      continue;
    }
    if (key == "element") {
      PlyElement element;
      if (words.size() != 3 || !ParseInt(words[2], &element.count))
        return error("malformed element line " + Quote(line) + ", expected 'element NAME COUNT'");
      element.name = std::string(words[1]);
      element.line = line_no;
      for (const auto& e : header.elements)
        if (e.name == element.name) return error("second element named " + Quote(words[1]));
      header.elements.push_back(std::move(element));
      continue;
    }
    if (key == "property") {
      if (header.elements.empty()) return error("property before any element");
      PlyProperty property;
      if (words.size() == 5 && words[1] == "list") {
        const auto count_type = ParsePlyType(words[2]);
        const auto item_type = ParsePlyType(words[3]);
        if (!count_type || !item_type) return error("unknown type in " + Quote(line));
        if (!io_detail::IsIntegerType(*count_type))
          return error("list count type " + Quote(words[2]) + " is not an integer type");
        property.is_list = true;
        property.count_type = *count_type;
        property.type = *item_type;
        property.name = std::string(words[4]);
      } else if (words.size() == 3 && words[1] != "list") {
        const auto type = ParsePlyType(words[1]);
        if (!type) return error("unknown property type " + Quote(words[1]));
        property.type = *type;
        property.name = std::string(words[2]);
      } else {
        return error("malformed property line " + Quote(line));
      }
      header.elements.back().properties.push_back(std::move(property));
      continue;
    }
    return error("unknown header line " + Quote(line));
  }
  if (!have_format) return InvalidArgument(name + ": header has no format line");
  return header;
}

// ---------------------------------------------------------------------------------------------
// Columns: where the values of the properties we use go.

enum class ColumnKind { kFloat, kDouble, kInt64 };

struct Column {
  int property = -1;  ///< index in the element; -1 = not in the file
  ColumnKind kind = ColumnKind::kFloat;
  void* data = nullptr;
  size_t stride = 1;  ///< in elements of the column's type

  void Store(size_t i, double v) const {
    switch (kind) {
      case ColumnKind::kFloat:
        static_cast<float*>(data)[i * stride] = io_detail::SaturateToFloat(v);
        break;
      case ColumnKind::kDouble:
        static_cast<double*>(data)[i * stride] = v;
        break;
      // Only integer-typed properties feed int64 columns (checked in the header), so v is an
      // integer within int64 range.
      case ColumnKind::kInt64:
        static_cast<int64_t*>(data)[i * stride] = static_cast<int64_t>(v);
        break;
    }
  }
};

template <typename Dst>
void CopyTypedColumn(const PlyProperty& property,
                     bool swap,
                     const uint8_t* src,
                     size_t src_stride,
                     size_t n,
                     const Column& column) {
  Dst* dst = static_cast<Dst*>(column.data);
  if constexpr (std::is_same_v<Dst, float>) {
    if (property.type == ScalarType::kF64) {
      for (size_t i = 0; i < n; ++i, src += src_stride)
        column.Store(i, io_detail::LoadScalar<double>(src, swap));
      return;
    }
  }
  io_detail::CopyColumn(property.type, swap, src, src_stride, n, dst, column.stride);
}

void CopyColumnFixed(const PlyElement& element,
                     const Column& column,
                     bool swap,
                     const uint8_t* base,
                     size_t stride,
                     size_t n,
                     const std::vector<size_t>& offsets) {
  if (column.property < 0) return;
  const PlyProperty& property = element.properties[column.property];
  const uint8_t* src = base + offsets[column.property];
  switch (column.kind) {
    case ColumnKind::kFloat:
      CopyTypedColumn<float>(property, swap, src, stride, n, column);
      break;
    case ColumnKind::kDouble:
      CopyTypedColumn<double>(property, swap, src, stride, n, column);
      break;
    case ColumnKind::kInt64:
      CopyTypedColumn<int64_t>(property, swap, src, stride, n, column);
      break;
  }
}

/// Reads one element's data into `columns` (which may be empty: the element is skipped).
class ElementReader {
 public:
  ElementReader(std::span<const uint8_t> bytes, const PlyHeader& header, const std::string& name)
      : bytes_(bytes),
        header_(header),
        name_(name),
        pos_(header.data_offset),
        line_(header.data_line) {}

  /// Room check before the caller allocates columns: the data left can hold `element`.
  Status CheckRoom(const PlyElement& element) const {
    const size_t left = bytes_.size() - pos_;
    const uint64_t count = element.count;
    if (element.properties.empty() || count == 0) return {};
    if (header_.encoding == Encoding::kAscii) {
      // An entry takes at least 2 bytes ("v\n"). The exact check happens while parsing, with
      // the line number; this bound only keeps a small file from making us allocate a lot.
      if (count > left / 2 + 1)
        return DataLoss(name_ + ": header declares " + std::to_string(count) + " " + element.name +
                        " entries, but only " + std::to_string(left) +
                        " bytes of data follow (truncated file)");
      return {};
    }
    const size_t entry = element.MinEntryBytes();
    if (count > left / entry)
      return DataLoss(name_ + ": header declares " + std::to_string(count) + " " + element.name +
                      " entries of " + (element.HasLists() ? "at least " : "") +
                      std::to_string(entry) + " bytes, data ends after " +
                      (element.HasLists() ? "at most " : "") + std::to_string(left / entry) +
                      " (truncated file)");
    return {};
  }

  Status Read(const PlyElement& element, const std::vector<Column>& columns) {
    if (element.properties.empty() || element.count == 0) return {};
    if (Status s = CheckRoom(element); !s.ok()) return s;
    if (header_.encoding == Encoding::kAscii) return ReadAscii(element, columns);
    if (!element.HasLists()) return ReadBinaryFixed(element, columns);
    return ReadBinaryGeneric(element, columns);
  }

  /// Where the next element's data starts.
  const uint8_t* Here() const { return bytes_.data() + pos_; }

  /// After the last element: nothing but (ascii) whitespace may follow.
  Status CheckEnd() {
    if (header_.encoding == Encoding::kAscii) {
      std::string_view token;
      if (NextToken(&token))
        return InvalidArgument(name_ + ": line " + std::to_string(line_) +
                               ": unexpected data after the last element: " + Quote(token));
      return {};
    }
    if (pos_ != bytes_.size())
      return InvalidArgument(name_ + ": " + std::to_string(bytes_.size() - pos_) +
                             " bytes of unexpected data after the last element");
    return {};
  }

 private:
  bool Swap() const {
    const bool file_little = header_.encoding == Encoding::kBinaryLittleEndian;
    return file_little != (std::endian::native == std::endian::little);
  }

  // Map of property index -> column, for the entry-by-entry paths.
  static std::vector<const Column*> ColumnOf(const PlyElement& element,
                                             const std::vector<Column>& columns) {
    std::vector<const Column*> of(element.properties.size(), nullptr);
    for (const auto& c : columns)
      if (c.property >= 0) of[c.property] = &c;
    return of;
  }

  Status ReadBinaryFixed(const PlyElement& element, const std::vector<Column>& columns) {
    const size_t stride = element.MinEntryBytes();
    const size_t n = element.count;  // CheckRoom: n * stride fits in the data
    std::vector<size_t> offsets(element.properties.size());
    size_t off = 0;
    for (size_t p = 0; p < element.properties.size(); ++p) {
      offsets[p] = off;
      off += io_detail::ScalarSize(element.properties[p].type);
    }
    const uint8_t* base = bytes_.data() + pos_;
    for (const auto& c : columns) CopyColumnFixed(element, c, Swap(), base, stride, n, offsets);
    pos_ += n * stride;
    return {};
  }

  Status ReadBinaryGeneric(const PlyElement& element, const std::vector<Column>& columns) {
    const auto of = ColumnOf(element, columns);
    const bool swap = Swap();
    const size_t size = bytes_.size();
    for (uint64_t i = 0; i < element.count; ++i) {
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (!property.is_list) {
          const size_t bytes = io_detail::ScalarSize(property.type);
          if (bytes > size - pos_) return Truncated(element, i);
          if (of[p])
            of[p]->Store(i, io_detail::LoadAsDouble(property.type, bytes_.data() + pos_, swap));
          pos_ += bytes;
          continue;
        }
        const size_t count_bytes = io_detail::ScalarSize(property.count_type);
        if (count_bytes > size - pos_) return Truncated(element, i);
        const double count =
            io_detail::LoadAsDouble(property.count_type, bytes_.data() + pos_, swap);
        pos_ += count_bytes;
        if (count < 0)
          return InvalidArgument(name_ + ": " + element.name + " " + std::to_string(i) + ": list " +
                                 Quote(property.name) + " has negative length " +
                                 std::to_string(static_cast<int64_t>(count)));
        const size_t item = io_detail::ScalarSize(property.type);
        if (count > static_cast<double>((size - pos_) / item)) return Truncated(element, i);
        pos_ += static_cast<size_t>(count) * item;
      }
    }
    return {};
  }

  Status ReadAscii(const PlyElement& element, const std::vector<Column>& columns) {
    const auto of = ColumnOf(element, columns);
    std::string_view token;
    for (uint64_t i = 0; i < element.count; ++i) {
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        double value = 0;
        if (property.is_list) {
          if (!NextToken(&token)) return Truncated(element, i);
          if (!io_detail::ParseToken(token, property.count_type, &value) || value < 0)
            return BadToken(element, i, property, token, "list length");
          for (uint64_t k = 0; k < static_cast<uint64_t>(value); ++k) {
            double item = 0;
            if (!NextToken(&token)) return Truncated(element, i);
            if (!io_detail::ParseToken(token, property.type, &item))
              return BadToken(element, i, property, token, "list item");
          }
          continue;
        }
        if (!NextToken(&token)) return Truncated(element, i);
        if (!io_detail::ParseToken(token, property.type, &value))
          return BadToken(element, i, property, token, "value");
        if (of[p]) of[p]->Store(i, value);
      }
    }
    return {};
  }

  // Next whitespace-separated token; counts lines.
  bool NextToken(std::string_view* token) {
    const uint8_t* d = bytes_.data();
    const size_t size = bytes_.size();
    while (pos_ < size && IsSpace(d[pos_])) {
      if (d[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ == size) return false;
    const size_t start = pos_;
    token_line_ = line_;
    while (pos_ < size && !IsSpace(d[pos_])) ++pos_;
    *token = std::string_view(reinterpret_cast<const char*>(d) + start, pos_ - start);
    return true;
  }

  Status Truncated(const PlyElement& element, uint64_t i) const {
    // Ascii: the line of the last value read, where the data stops.
    std::string where = header_.encoding == Encoding::kAscii
                            ? "line " + std::to_string(token_line_) + ": "
                            : std::string();
    return DataLoss(name_ + ": " + where + "data ends in " + element.name + " " +
                    std::to_string(i) + " of " + std::to_string(element.count) +
                    " declared by the header (truncated file)");
  }

  Status BadToken(const PlyElement& element,
                  uint64_t i,
                  const PlyProperty& property,
                  std::string_view token,
                  const char* what) const {
    return InvalidArgument(name_ + ": line " + std::to_string(line_) + ": " + element.name + " " +
                           std::to_string(i) + " property " + Quote(property.name) + ": " +
                           Quote(token) + " is not a valid " + what + " of its type");
  }

  std::span<const uint8_t> bytes_;
  const PlyHeader& header_;
  const std::string& name_;
  size_t pos_;
  int line_;
  int token_line_ = line_;  ///< line of the last token returned
};

// ---------------------------------------------------------------------------------------------

constexpr const char* kIntensityNames[] = {"intensity", "scalar_intensity", "reflectance",
                                           "remission", "rssi"};
constexpr const char* kProfileNames[] = {"device_time_us", "host_time_us", "encoder_ticks",
                                         "sweep_angle_rad", "sweep_position_m"};

struct VertexProps {
  int x = -1, y = -1, z = -1, intensity = -1, red = -1, green = -1, blue = -1, row = -1, col = -1,
      label = -1;
};

Expected<VertexProps> FindVertexProps(const PlyElement& vertex, const std::string& name) {
  VertexProps v;
  v.x = vertex.Find("x");
  v.y = vertex.Find("y");
  v.z = vertex.Find("z");
  for (const char* n : kIntensityNames) {
    if ((v.intensity = vertex.Find(n)) >= 0) break;
  }
  v.red = vertex.Find("red");
  v.green = vertex.Find("green");
  v.blue = vertex.Find("blue");
  v.row = vertex.Find("row");
  v.col = vertex.Find("col");
  v.label = vertex.Find("label");
  const std::string where = name + ": line " + std::to_string(vertex.line) + ": vertex element ";
  if (v.x < 0 || v.y < 0 || v.z < 0)
    return InvalidArgument(where + "lacks property " +
                           std::string(v.x < 0 ? "x" : (v.y < 0 ? "y" : "z")));
  if ((v.row < 0) != (v.col < 0))
    return InvalidArgument(where + "has " + (v.row < 0 ? "col but no row" : "row but no col"));
  if (v.red < 0 || v.green < 0 || v.blue < 0) v.red = v.green = v.blue = -1;  // partial: ignored
  struct Use {
    int index;
    bool integer;
  };
  for (const Use& use : {Use{v.x, false}, Use{v.y, false}, Use{v.z, false}, Use{v.intensity, false},
                         Use{v.red, false}, Use{v.green, false}, Use{v.blue, false},
                         Use{v.row, true}, Use{v.col, true}, Use{v.label, true}}) {
    if (use.index < 0) continue;
    const PlyProperty& p = vertex.properties[use.index];
    if (p.is_list) return InvalidArgument(where + "property " + Quote(p.name) + " is a list");
    if (use.integer && !io_detail::IsIntegerType(p.type))
      return InvalidArgument(where + "property " + Quote(p.name) + " must have an integer type");
  }
  return v;
}

Status CheckProfileProps(const PlyElement& profile, const std::string& name) {
  for (const char* n : kProfileNames) {
    const int i = profile.Find(n);
    if (i >= 0 && profile.properties[i].is_list)
      return InvalidArgument(name + ": line " + std::to_string(profile.line) +
                             ": profile property " + Quote(n) + " is a list");
  }
  return {};
}

Expected<int64_t> ToInt64(double v, const std::string& what) {
  if (!std::isfinite(v) || std::fabs(v) >= 9.2e18)
    return InvalidArgument(what + " = " + std::to_string(v) + " is not a representable integer");
  return static_cast<int64_t>(std::llround(v));
}

/// Integer colour is taken as 0..255 (clamped); floating-point colour is 0..1 if no value in
/// the file exceeds 1, else 0..255. Returns the factor to 0..255.
template <typename MaxValue>
float ColourScale(bool float_colour, MaxValue max_value) {
  return float_colour && max_value() <= 1.0f ? 255.0f : 1.0f;
}

uint8_t ColourByte(float v, float scale) {
  if (!(v == v)) return 0;  // NaN
  const float s = std::round(v * scale);
  return static_cast<uint8_t>(std::clamp(s, 0.0f, 255.0f));
}

/// The vertices of an organised file as read into columns (ascii, or binary with lists).
struct StagedVertices {
  const Scan::Cloud::VectorType& xyz;
  const std::vector<float>& intensity;
  const std::vector<float>& colour;  ///< r g b interleaved
  const std::vector<int64_t>& row_col;
  const std::vector<int64_t>& label;

  int64_t Row(size_t i) const { return row_col[2 * i]; }
  int64_t Col(size_t i) const { return row_col[2 * i + 1]; }
  pcl::PointXYZ Xyz(size_t i) const { return xyz[i]; }
  float Intensity(size_t i) const { return intensity[i]; }
  float Colour(size_t i, int k) const { return colour[3 * i + k]; }
  int64_t Label(size_t i) const { return label[i]; }
  float MaxColour() const {
    float m = 0.0f;
    for (float v : colour)
      if (v == v) m = std::max(m, v);
    return m;
  }
};

/// The vertices of an organised binary file without list properties, read in place from the
/// file buffer: the grid is filled straight from the file, without staging columns (a 1.1 M
/// point sweep would otherwise touch some 60 MB of extra memory).
class DirectVertices {
 public:
  DirectVertices(const uint8_t* data, const PlyElement& vertex, const VertexProps& props, bool swap)
      : data_(data), stride_(vertex.MinEntryBytes()), n_(vertex.count) {
    std::vector<size_t> offsets;
    size_t off = 0;
    for (const auto& p : vertex.properties) {
      offsets.push_back(off);
      off += io_detail::ScalarSize(p.type);
    }
    const int index[kSlots] = {props.x,     props.y,    props.z,   props.intensity, props.red,
                               props.green, props.blue, props.row, props.col,       props.label};
    for (int k = 0; k < kSlots; ++k) {
      if (index[k] < 0) continue;
      offset_[k] = offsets[index[k]];
      load_[k] = MakeLoader(vertex.properties[index[k]].type, swap);
    }
  }

  int64_t Row(size_t i) const { return static_cast<int64_t>(Get(kRow, i)); }
  int64_t Col(size_t i) const { return static_cast<int64_t>(Get(kCol, i)); }
  pcl::PointXYZ Xyz(size_t i) const {
    return {io_detail::SaturateToFloat(Get(kX, i)), io_detail::SaturateToFloat(Get(kY, i)),
            io_detail::SaturateToFloat(Get(kZ, i))};
  }
  float Intensity(size_t i) const { return io_detail::SaturateToFloat(Get(kIntensity, i)); }
  float Colour(size_t i, int k) const { return io_detail::SaturateToFloat(Get(kRed + k, i)); }
  int64_t Label(size_t i) const { return static_cast<int64_t>(Get(kLabel, i)); }
  float MaxColour() const {
    float m = 0.0f;
    for (size_t i = 0; i < n_; ++i)
      for (int k = 0; k < 3; ++k) {
        const float v = Colour(i, k);
        if (v == v) m = std::max(m, v);
      }
    return m;
  }

 private:
  enum Slot { kX, kY, kZ, kIntensity, kRed, kGreen, kBlue, kRow, kCol, kLabel, kSlots };
  using Loader = double (*)(const uint8_t*);

  template <typename T, bool kSwap>
  static double Load(const uint8_t* p) {
    return static_cast<double>(io_detail::LoadScalar<T>(p, kSwap));
  }
  static Loader MakeLoader(ScalarType type, bool swap) {
    return io_detail::VisitScalarType(type, [swap](auto tag) -> Loader {
      using T = decltype(tag);
      return swap ? &Load<T, true> : &Load<T, false>;
    });
  }
  double Get(int slot, size_t i) const { return load_[slot](data_ + i * stride_ + offset_[slot]); }

  const uint8_t* data_;
  size_t stride_;
  size_t n_;
  size_t offset_[kSlots] = {};
  Loader load_[kSlots] = {};
};

/// The layout this product writes (float x, y, z[, intensity], int row, col; native byte
/// order; no colour or label), read with plain typed loads. DirectVertices' per-field loader
/// calls (8 indirect calls and double conversions per vertex) were most of a 1.1 M-point
/// read; a float through SaturateToFloat(double) is the float itself, so the scan is the same.
class NativeVertices {
 public:
  static bool Fits(const PlyElement& vertex, const VertexProps& props, bool swap) {
    const auto is = [&](int index, ScalarType type) {
      return index >= 0 && vertex.properties[static_cast<size_t>(index)].type == type;
    };
    return !swap && props.red < 0 && props.label < 0 && is(props.x, ScalarType::kF32) &&
           is(props.y, ScalarType::kF32) && is(props.z, ScalarType::kF32) &&
           (props.intensity < 0 || is(props.intensity, ScalarType::kF32)) &&
           is(props.row, ScalarType::kI32) && is(props.col, ScalarType::kI32);
  }
  NativeVertices(const uint8_t* data, const PlyElement& vertex, const VertexProps& props)
      : data_(data), stride_(vertex.MinEntryBytes()) {
    std::vector<size_t> offsets;
    size_t off = 0;
    for (const auto& p : vertex.properties) {
      offsets.push_back(off);
      off += io_detail::ScalarSize(p.type);
    }
    x_ = offsets[static_cast<size_t>(props.x)], y_ = offsets[static_cast<size_t>(props.y)];
    z_ = offsets[static_cast<size_t>(props.z)];
    intensity_ = props.intensity >= 0 ? offsets[static_cast<size_t>(props.intensity)] : 0;
    row_ = offsets[static_cast<size_t>(props.row)], col_ = offsets[static_cast<size_t>(props.col)];
  }

  int64_t Row(size_t i) const { return Load<int32_t>(i, row_); }
  int64_t Col(size_t i) const { return Load<int32_t>(i, col_); }
  pcl::PointXYZ Xyz(size_t i) const {
    return {Load<float>(i, x_), Load<float>(i, y_), Load<float>(i, z_)};
  }
  float Intensity(size_t i) const { return Load<float>(i, intensity_); }
  float Colour(size_t, int) const { return 0.0f; }  // Fits() excludes colour
  int64_t Label(size_t) const { return 0; }         // and labels
  float MaxColour() const { return 0.0f; }

 private:
  template <typename T>
  T Load(size_t i, size_t offset) const {
    T v;
    std::memcpy(&v, data_ + i * stride_ + offset, sizeof(T));
    return v;
  }

  const uint8_t* data_;
  size_t stride_;
  size_t x_ = 0, y_ = 0, z_ = 0, intensity_ = 0, row_ = 0, col_ = 0;
};

/// Builds the grid of an organised file from its vertices (in any order): checks row/col
/// against the grid comment or derives the grid from them, rejects duplicates, fills
/// unvisited cells with NaN / kNoEcho.
template <typename Vertices>
Expected<Scan> BuildOrganised(const Vertices& v,
                              const PlyElement& vertex,
                              const VertexProps& props,
                              bool float_colour,
                              const PlyHeader& header,
                              const ScanReadOptions& options,
                              const std::string& name) {
  const size_t n = vertex.count;
  int64_t rows = 0, cols = 0;
  for (size_t i = 0; i < n; ++i) {
    const int64_t r = v.Row(i), c = v.Col(i);
    if (r < 0 || c < 0)
      return InvalidArgument(name + ": vertex " + std::to_string(i) + ": negative " +
                             (r < 0 ? "row " + std::to_string(r) : "col " + std::to_string(c)));
    if (header.grid && (r >= header.grid->first || c >= header.grid->second))
      return InvalidArgument(name + ": vertex " + std::to_string(i) + ": (row " +
                             std::to_string(r) + ", col " + std::to_string(c) + ") outside the " +
                             std::to_string(header.grid->first) + " x " +
                             std::to_string(header.grid->second) + " grid of line " +
                             std::to_string(header.grid_line));
    rows = std::max(rows, r + 1);
    cols = std::max(cols, c + 1);
  }
  if (header.grid) {
    rows = header.grid->first;  // checked against the limit with the header
    cols = header.grid->second;
  } else if (rows > INT_MAX || cols > INT_MAX ||
             static_cast<uint64_t>(rows) > options.max_points / static_cast<uint64_t>(cols)) {
    return InvalidArgument(name + ": row/col values span a grid of " + std::to_string(rows) +
                           " x " + std::to_string(cols) + ", more than the limit of " +
                           std::to_string(options.max_points) + " points");
  }

  Scan scan = Scan::Organised(static_cast<int>(rows), static_cast<int>(cols));
  const size_t cells = scan.size();
  const bool has_intensity = props.intensity >= 0, has_rgb = props.red >= 0,
             has_label = props.label >= 0;
  if (has_intensity) scan.intensity.assign(cells, 0.0f);
  if (has_rgb) scan.rgb.assign(cells, Rgb{});
  if (has_label) scan.label.assign(cells, 0);
  const float scale = ColourScale(has_rgb && float_colour, [&] { return v.MaxColour(); });
  auto& pts = scan.points->points;
  size_t valid = 0;
  for (size_t i = 0; i < n; ++i) {
    const size_t cell =
        static_cast<size_t>(v.Row(i)) * static_cast<size_t>(cols) + static_cast<size_t>(v.Col(i));
    // Every cell starts as kNoEcho; a visited one is kValid or kInvalid.
    if (scan.status[cell] != ReturnStatus::kNoEcho)
      return InvalidArgument(name + ": vertex " + std::to_string(i) + ": cell (row " +
                             std::to_string(v.Row(i)) + ", col " + std::to_string(v.Col(i)) +
                             ") appears twice");
    const pcl::PointXYZ p = v.Xyz(i);
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      pts[cell] = p;
      scan.status[cell] = ReturnStatus::kValid;
      ++valid;
    } else {
      scan.status[cell] = ReturnStatus::kInvalid;  // stays NaN
    }
    if (has_intensity) scan.intensity[cell] = v.Intensity(i);
    if (has_rgb)
      scan.rgb[cell] = Rgb{ColourByte(v.Colour(i, 0), scale), ColourByte(v.Colour(i, 1), scale),
                           ColourByte(v.Colour(i, 2), scale)};
    if (has_label) {
      const int64_t l = v.Label(i);
      if (l < 0 || l > static_cast<int64_t>(UINT32_MAX))
        return InvalidArgument(name + ": vertex " + std::to_string(i) + ": label " +
                               std::to_string(l) + " outside 0.." + std::to_string(UINT32_MAX));
      scan.label[cell] = static_cast<uint32_t>(l);
    }
  }
  if (valid == 0)
    return InvalidArgument(name + ": no valid points (all " + std::to_string(n) +
                           " vertices have non-finite coordinates)");
  return scan;
}

}  // namespace

Expected<Scan> ParsePly(std::span<const uint8_t> bytes,
                        const std::string& name,
                        const ScanReadOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return Status(s.code(), name + ": " + s.message());
  auto parsed = ParseHeader(bytes, name);
  if (!parsed.ok()) return parsed.status();
  const PlyHeader& header = *parsed;

  const PlyElement* vertex = nullptr;
  const PlyElement* profile = nullptr;
  for (const auto& e : header.elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "profile") profile = &e;
  }
  if (vertex == nullptr) return InvalidArgument(name + ": header declares no vertex element");
  if (vertex->count == 0) return InvalidArgument(name + ": header declares 0 vertices (no points)");
  if (vertex->count > options.max_points)
    return InvalidArgument(name + ": header declares " + std::to_string(vertex->count) +
                           " vertices, more than the limit of " +
                           std::to_string(options.max_points));
  auto props_or = FindVertexProps(*vertex, name);
  if (!props_or.ok()) return props_or.status();
  const VertexProps props = *props_or;
  const bool organised = props.row >= 0;
  const bool float_colour =
      props.red >= 0 && !(io_detail::IsIntegerType(vertex->properties[props.red].type) &&
                          io_detail::IsIntegerType(vertex->properties[props.green].type) &&
                          io_detail::IsIntegerType(vertex->properties[props.blue].type));
  if (profile) {
    if (Status s = CheckProfileProps(*profile, name); !s.ok()) return s;
    if (profile->count > options.max_points)
      return InvalidArgument(name + ": header declares " + std::to_string(profile->count) +
                             " profiles, more than the limit of " +
                             std::to_string(options.max_points));
  }
  if (header.grid) {
    const auto [rows, cols] = *header.grid;
    if (rows > INT_MAX || cols > INT_MAX ||
        static_cast<uint64_t>(rows) > options.max_points / static_cast<uint64_t>(cols))
      return InvalidArgument(name + ": line " + std::to_string(header.grid_line) + ": grid " +
                             std::to_string(rows) + " x " + std::to_string(cols) +
                             " exceeds the limit of " + std::to_string(options.max_points) +
                             " points");
  }

  // Organised binary vertices without lists are read in place (DirectVertices); all other
  // vertices go into columns first. xyz columns use the cloud's point layout (16 bytes a
  // point), so an unorganised file's points need no further copy.
  const size_t n = vertex->count;
  const bool direct = organised && header.encoding != Encoding::kAscii && !vertex->HasLists();
  ElementReader reader(bytes, header, name);
  const uint8_t* vertex_data = nullptr;
  Scan::Cloud::VectorType xyz;
  std::vector<float> intensity, colour;
  std::vector<int64_t> row_col, label;
  std::vector<double> profile_values;
  for (const auto& element : header.elements) {
    std::vector<Column> columns;
    if (&element == vertex && direct) {
      vertex_data = reader.Here();
    } else if (&element == vertex) {
      if (Status s = reader.CheckRoom(element); !s.ok()) return s;  // before allocating
      xyz.resize(n);
      float* base = xyz.data()->data;
      constexpr size_t kStride = sizeof(pcl::PointXYZ) / sizeof(float);
      columns.push_back({props.x, ColumnKind::kFloat, base + 0, kStride});
      columns.push_back({props.y, ColumnKind::kFloat, base + 1, kStride});
      columns.push_back({props.z, ColumnKind::kFloat, base + 2, kStride});
      if (props.intensity >= 0) {
        intensity.resize(n);
        columns.push_back({props.intensity, ColumnKind::kFloat, intensity.data(), 1});
      }
      if (props.red >= 0) {
        colour.resize(3 * n);
        columns.push_back({props.red, ColumnKind::kFloat, colour.data() + 0, 3});
        columns.push_back({props.green, ColumnKind::kFloat, colour.data() + 1, 3});
        columns.push_back({props.blue, ColumnKind::kFloat, colour.data() + 2, 3});
      }
      if (organised) {
        row_col.resize(2 * n);
        columns.push_back({props.row, ColumnKind::kInt64, row_col.data() + 0, 2});
        columns.push_back({props.col, ColumnKind::kInt64, row_col.data() + 1, 2});
      }
      if (props.label >= 0) {
        label.resize(n);
        columns.push_back({props.label, ColumnKind::kInt64, label.data(), 1});
      }
    } else if (&element == profile && organised && element.count > 0) {
      // (count 0: nothing to stage, and no column may point into an empty vector; the row
      // count check of the assembly names the missing profiles.)
      if (Status s = reader.CheckRoom(element); !s.ok()) return s;
      constexpr size_t kFields = std::size(kProfileNames);
      profile_values.assign(element.count * kFields, 0.0);
      for (size_t f = 0; f < kFields; ++f) {
        const int p = element.Find(kProfileNames[f]);
        if (p < 0) {
          // Absent property: the ProfileInfo default (0 for counters, NaN for the sweep).
          const double fill = f < 3 ? 0.0 : std::numeric_limits<double>::quiet_NaN();
          for (size_t i = 0; i < element.count; ++i) profile_values[i * kFields + f] = fill;
        }
        columns.push_back({p, ColumnKind::kDouble, profile_values.data() + f, kFields});
      }
    }
    if (Status s = reader.Read(element, columns); !s.ok()) return s;
  }
  if (Status s = reader.CheckEnd(); !s.ok()) return s;

  // Assembly.
  Scan scan;
  if (organised) {
    const bool swap = (header.encoding == Encoding::kBinaryLittleEndian) !=
                      (std::endian::native == std::endian::little);
    auto built = !direct ? BuildOrganised(StagedVertices{xyz, intensity, colour, row_col, label},
                                          *vertex, props, float_colour, header, options, name)
                 : NativeVertices::Fits(*vertex, props, swap)
                     ? BuildOrganised(NativeVertices(vertex_data, *vertex, props), *vertex, props,
                                      float_colour, header, options, name)
                     : BuildOrganised(DirectVertices(vertex_data, *vertex, props, swap), *vertex,
                                      props, float_colour, header, options, name);
    if (!built.ok()) return built.status();
    scan = std::move(*built);
  } else {
    scan.points->points = std::move(xyz);
    scan.points->width = static_cast<uint32_t>(n);
    scan.points->height = 1;
    if (io_detail::ClassifyPoints(scan, ReturnStatus::kInvalid) == 0)
      return InvalidArgument(name + ": no valid points (all " + std::to_string(n) +
                             " vertices have non-finite coordinates)");
    scan.intensity = std::move(intensity);
    if (!colour.empty()) {
      const float scale = ColourScale(float_colour, [&] {
        return StagedVertices{xyz, intensity, colour, row_col, label}.MaxColour();
      });
      scan.rgb.resize(n);
      for (size_t i = 0; i < n; ++i)
        scan.rgb[i] = Rgb{ColourByte(colour[3 * i], scale), ColourByte(colour[3 * i + 1], scale),
                          ColourByte(colour[3 * i + 2], scale)};
    }
    if (!label.empty()) {
      scan.label.resize(n);
      for (size_t i = 0; i < n; ++i) {
        if (label[i] < 0 || label[i] > static_cast<int64_t>(UINT32_MAX))
          return InvalidArgument(name + ": vertex " + std::to_string(i) + ": label " +
                                 std::to_string(label[i]) + " outside 0.." +
                                 std::to_string(UINT32_MAX));
        scan.label[i] = static_cast<uint32_t>(label[i]);
      }
    }
  }
  if (!header.frame_id.empty()) scan.frame_id = header.frame_id;
  if (organised && profile != nullptr) {
    if (profile->count != static_cast<uint64_t>(scan.rows()))
      return InvalidArgument(name + ": line " + std::to_string(profile->line) + ": " +
                             std::to_string(profile->count) + " profile entries for a grid of " +
                             std::to_string(scan.rows()) + " rows");
    constexpr size_t kFields = std::size(kProfileNames);
    scan.profiles.resize(profile->count);
    for (size_t r = 0; r < profile->count; ++r) {
      const double* v = &profile_values[r * kFields];
      ProfileInfo& info = scan.profiles[r];
      int64_t* ints[3] = {&info.device_time_us, &info.host_time_us, &info.encoder_ticks};
      for (size_t f = 0; f < 3; ++f) {
        auto value =
            ToInt64(v[f], name + ": profile " + std::to_string(r) + ": " + kProfileNames[f]);
        if (!value.ok()) return value.status();
        *ints[f] = *value;
      }
      info.sweep_angle_rad = v[3];
      info.sweep_position_m = v[4];
    }
  }
  assert(scan.Validate().ok() && "the reader built an inconsistent scan");
  return scan;
}

Expected<Scan> ReadPly(const std::string& path, const ScanReadOptions& options) {
  auto bytes = io_detail::ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  return ParsePly(*bytes, path, options);
}

// ---------------------------------------------------------------------------------------------
// Writing.

namespace {

class PlyOut {
 public:
  PlyOut(std::vector<uint8_t>& out, PlyFormat format)
      : out_(out),
        ascii_(format == PlyFormat::kAscii),
        swap_((format == PlyFormat::kBinaryBigEndian) ==
              (std::endian::native == std::endian::little)) {}

  template <typename T>
  void Put(T v) {
    if (ascii_) {
      if (!first_) text_ += ' ';
      first_ = false;
      if constexpr (std::is_same_v<T, uint8_t>)
        io_detail::AppendNumber(text_, static_cast<unsigned>(v));
      else
        io_detail::AppendNumber(text_, v);
    } else {
      io_detail::AppendScalar(out_, v, swap_);
    }
  }
  void EndEntry() {
    if (!ascii_) return;
    text_ += '\n';
    first_ = true;
    if (text_.size() > (1 << 16)) Flush();
  }
  void Flush() {
    out_.insert(out_.end(), text_.begin(), text_.end());
    text_.clear();
  }

 private:
  std::vector<uint8_t>& out_;
  bool ascii_;
  bool swap_;
  bool first_ = true;
  std::string text_;
};

}  // namespace

Status WritePly(const Scan& scan, const std::string& path, const PlyWriteOptions& options) {
  if (Status s = scan.Validate(); !s.ok())
    return InvalidArgument(path + ": cannot write an inconsistent scan: " + s.message());
  if (scan.CountValid() == 0)
    return InvalidArgument(path + ": scan has no valid points; readers reject such a file");
  for (char c : scan.frame_id)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return InvalidArgument(path + ": frame_id " + Quote(scan.frame_id) +
                             " contains a control character");
  const bool organised = options.organised && scan.IsOrganised();
  const bool with_profiles = organised && !scan.profiles.empty();
  if (with_profiles) {
    for (size_t r = 0; r < scan.profiles.size(); ++r) {
      const auto& p = scan.profiles[r];
      for (int64_t v : {p.device_time_us, p.host_time_us, p.encoder_ticks})
        if (v > kMaxExactInt || v < -kMaxExactInt)
          return OutOfRange(path + ": profile " + std::to_string(r) + " holds " +
                            std::to_string(v) +
                            ", beyond 2^53, which a PLY double cannot store exactly");
    }
  }

  std::vector<size_t> indices;
  if (organised) {
    indices.reserve(scan.size());
    for (size_t i = 0; i < scan.size(); ++i)
      if (scan.IsValid(i)) indices.push_back(i);
  }
  const size_t n = organised ? indices.size() : scan.size();

  std::string head = "ply\nformat ";
  head += options.format == PlyFormat::kAscii             ? "ascii"
          : options.format == PlyFormat::kBinaryBigEndian ? "binary_big_endian"
                                                          : "binary_little_endian";
  head += " 1.0\ncomment written by stevedore\n";
  if (!scan.frame_id.empty()) head += "comment stevedore_frame " + scan.frame_id + "\n";
  if (organised)
    head += "comment stevedore_grid " + std::to_string(scan.rows()) + " " +
            std::to_string(scan.cols()) + "\n";
  head += "element vertex " + std::to_string(n) + "\n";
  head += "property float x\nproperty float y\nproperty float z\n";
  if (scan.HasIntensity()) head += "property float intensity\n";
  if (scan.HasRgb()) head += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (scan.HasLabel()) head += "property uint label\n";
  if (organised) head += "property int row\nproperty int col\n";
  if (with_profiles) {
    head += "element profile " + std::to_string(scan.profiles.size()) + "\n";
    for (const char* f : kProfileNames) head += std::string("property double ") + f + "\n";
  }
  head += "end_header\n";

  std::vector<uint8_t> out(head.begin(), head.end());
  size_t entry = 12 + (scan.HasIntensity() ? 4 : 0) + (scan.HasRgb() ? 3 : 0) +
                 (scan.HasLabel() ? 4 : 0) + (organised ? 8 : 0);
  if (options.format == PlyFormat::kAscii) entry *= 3;  // a guess; it only sizes the reserve
  out.reserve(out.size() + n * entry + scan.profiles.size() * 40);
  PlyOut put(out, options.format);
  const auto& pts = scan.points->points;
  const int cols = scan.cols();
  for (size_t k = 0; k < n; ++k) {
    const size_t i = organised ? indices[k] : k;
    const bool valid = scan.IsValid(i);
    const auto& p = pts[i];
    if (valid) {
      put.Put(p.x);
      put.Put(p.y);
      put.Put(p.z);
    } else {
      put.Put(kNaN);
      put.Put(kNaN);
      put.Put(kNaN);
    }
    if (scan.HasIntensity()) put.Put(valid ? scan.intensity[i] : 0.0f);
    if (scan.HasRgb()) {
      put.Put(scan.rgb[i].r);
      put.Put(scan.rgb[i].g);
      put.Put(scan.rgb[i].b);
    }
    if (scan.HasLabel()) put.Put(scan.label[i]);
    if (organised) {
      put.Put(static_cast<int32_t>(i / static_cast<size_t>(cols)));
      put.Put(static_cast<int32_t>(i % static_cast<size_t>(cols)));
    }
    put.EndEntry();
  }
  if (with_profiles) {
    for (const auto& p : scan.profiles) {
      put.Put(static_cast<double>(p.device_time_us));
      put.Put(static_cast<double>(p.host_time_us));
      put.Put(static_cast<double>(p.encoder_ticks));
      put.Put(p.sweep_angle_rad);
      put.Put(p.sweep_position_m);
      put.EndEntry();
    }
  }
  put.Flush();
  return io_detail::WriteFileAtomic(path, out);
}

}  // namespace stevedore
