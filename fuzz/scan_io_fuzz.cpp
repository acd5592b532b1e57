// libFuzzer target: the PLY and PCD readers (vision/io), every encoding they accept (PLY ascii,
// binary little/big endian; PCD ascii, binary, binary_compressed with LZF), from memory.
//
// Properties checked on every input:
//  * nothing crashes, leaks or trips ASan/UBSan;
//  * a scan that is returned passes Scan::Validate() and has at least one point;
//  * a refusal has a one-line message;
//  * max_points holds: no scan larger than the bound is returned (absurd headers are refused
//    before allocating, so the fuzzer's 2 GB RSS limit is never reached).
#include <cstdint>
#include <span>

#include "fuzz/fuzz_check.hpp"
#include "vision/io/scan_io.hpp"

namespace {

using stevedore::Expected;
using stevedore::Scan;
using stevedore::fuzz::Check;
using stevedore::fuzz::CheckRefusal;

void CheckRead(const Expected<Scan>& scan, size_t max_points) {
  if (!scan.ok()) return CheckRefusal(scan.status());
  Check(scan->Validate().ok());
  Check(scan->size() >= 1 && scan->size() <= max_points);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  stevedore::ScanReadOptions options;
  options.max_points = 1 << 16;  // small enough for the fuzzer to reach the bound
  CheckRead(stevedore::ParsePly(bytes, "fuzz.ply", options), options.max_points);
  CheckRead(stevedore::ParsePcd(bytes, "fuzz.pcd", options), options.max_points);
  return 0;
}
