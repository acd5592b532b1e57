#pragma once
// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78, initial value and final XOR 0xFFFFFFFF):
// the checksum of the recording format (docs/recording-format.md). Table-driven, slicing by 8;
// no CPU-specific instructions, so the deployable build needs no -msse4.2.
// Check value: Crc32c("123456789") = 0xE3069283 (RFC 3720, B.4).

#include <cstddef>
#include <cstdint>

namespace stevedore::record {

/// Continues a CRC: Crc32c(ab) == Crc32cExtend(Crc32c(a), b). Start with crc = 0.
uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size);
inline uint32_t Crc32c(const void* data, size_t size) { return Crc32cExtend(0, data, size); }

}  // namespace stevedore::record
