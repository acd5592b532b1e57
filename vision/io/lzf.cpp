#include "vision/io/lzf.hpp"

#include <algorithm>
#include <cstring>
#include <string>

namespace stevedore {
namespace {

constexpr size_t kMaxLiteral = 32;         // control byte 0..31
constexpr size_t kMaxOffset = 1 << 13;     // 13 offset bits, stored as offset - 1
constexpr size_t kMaxMatch = 7 + 255 + 2;  // extended length byte, +2 implicit
constexpr int kHashBits = 14;

inline uint32_t Load3(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 16) | (static_cast<uint32_t>(p[1]) << 8) | p[2];
}
inline uint32_t Hash(uint32_t v) { return (v * 2654435761u) >> (32 - kHashBits); }

// Emits input[begin, end) as literal runs of at most 32 bytes.
void EmitLiterals(const uint8_t* begin, const uint8_t* end, std::vector<uint8_t>& out) {
  while (begin < end) {
    const size_t n = std::min<size_t>(kMaxLiteral, static_cast<size_t>(end - begin));
    out.push_back(static_cast<uint8_t>(n - 1));
    out.insert(out.end(), begin, begin + n);
    begin += n;
  }
}

}  // namespace

std::vector<uint8_t> LzfCompress(std::span<const uint8_t> input) {
  std::vector<uint8_t> out;
  const size_t n = input.size();
  out.reserve(n + n / kMaxLiteral + 16);
  if (n == 0) return out;
  const uint8_t* data = input.data();
  // table[h] = 1 + position of the last 3-byte sequence with hash h (0 = none).
  std::vector<size_t> table(size_t{1} << kHashBits, 0);
  size_t literal_start = 0;
  size_t ip = 0;
  while (ip + 2 < n) {
    const uint32_t v = Load3(data + ip);
    const uint32_t h = Hash(v);
    const size_t candidate = table[h];
    table[h] = ip + 1;
    if (candidate != 0) {
      const size_t ref = candidate - 1;
      const size_t distance = ip - ref;  // >= 1
      if (distance <= kMaxOffset && Load3(data + ref) == v) {
        const size_t max_len = std::min(kMaxMatch, n - ip);
        size_t len = 3;
        while (len < max_len && data[ref + len] == data[ip + len]) ++len;
        EmitLiterals(data + literal_start, data + ip, out);
        const size_t offset = distance - 1;
        const size_t l = len - 2;
        if (l < 7) {
          out.push_back(static_cast<uint8_t>((l << 5) | (offset >> 8)));
        } else {
          out.push_back(static_cast<uint8_t>((7 << 5) | (offset >> 8)));
          out.push_back(static_cast<uint8_t>(l - 7));
        }
        out.push_back(static_cast<uint8_t>(offset & 0xff));
        // Index the positions inside the match too: better ratio on repetitive data for a
        // small cost.
        for (size_t k = ip + 1; k < ip + len && k + 2 < n; ++k)
          table[Hash(Load3(data + k))] = k + 1;
        ip += len;
        literal_start = ip;
        continue;
      }
    }
    ++ip;
  }
  EmitLiterals(data + literal_start, data + n, out);
  return out;
}

Status LzfDecompress(std::span<const uint8_t> input, std::span<uint8_t> output) {
  const uint8_t* in = input.data();
  const size_t in_size = input.size();
  uint8_t* out = output.data();
  const size_t out_size = output.size();
  size_t ip = 0, op = 0;
  auto at = [](size_t pos) { return " at compressed byte " + std::to_string(pos); };
  while (ip < in_size) {
    const size_t token = ip;
    const size_t ctrl = in[ip++];
    if (ctrl < 32) {
      const size_t len = ctrl + 1;
      if (len > in_size - ip)
        return DataLoss("LZF literal run of " + std::to_string(len) + " bytes" + at(token) +
                        " runs past the end of the compressed data");
      if (len > out_size - op)
        return DataLoss("LZF literal run" + at(token) + " overflows the declared size of " +
                        std::to_string(out_size) + " bytes");
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return DataLoss("LZF back reference" + at(token) + " is truncated");
        len += in[ip++];
      }
      if (ip >= in_size) return DataLoss("LZF back reference" + at(token) + " is truncated");
      const size_t offset = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (offset > op)
        return DataLoss("LZF back reference" + at(token) + " points " + std::to_string(offset) +
                        " bytes back from output byte " + std::to_string(op) +
                        ", before the start");
      if (len > out_size - op)
        return DataLoss("LZF back reference" + at(token) + " overflows the declared size of " +
                        std::to_string(out_size) + " bytes");
      const uint8_t* ref = out + op - offset;
      if (offset >= len) {
        std::memcpy(out + op, ref, len);
      } else {
        for (size_t k = 0; k < len; ++k) out[op + k] = ref[k];  // overlapping: byte by byte
      }
      op += len;
    }
  }
  if (op != out_size)
    return DataLoss("LZF data ends after " + std::to_string(op) + " of " +
                    std::to_string(out_size) + " decompressed bytes");
  return {};
}

}  // namespace stevedore
