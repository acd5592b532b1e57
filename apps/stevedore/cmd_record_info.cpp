// stevedore record-info: checks a recording (docs/recording-format.md) and lists its frames.
#include <cstdio>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "record/recording.hpp"

namespace stevedore::cli {

int RunRecordInfo(int argc, char** argv) {
  const std::string cmd = "record-info";
  Args args(argc, argv, {"help"});
  if (Status s = args.CheckKnown({"help"}); !s.ok()) return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf(
        "usage: stevedore record-info FILE.stvrec...\n"
        "Verifies every checksum of each recording and prints its header and frames; exits 2 at\n"
        "the first damaged file, naming the frame and the damage.\n");
    return kExitOk;
  }
  if (args.positionals().empty()) return FailUsage(cmd, "expects at least one recording");
  for (const std::string& path : args.positionals()) {
    record::RecordingInfo info;
    auto rec = record::ReadRecording(path, &info);
    // A file whose header could not be read (missing, empty, a directory, another format)
    // has no version or frames to show: only the error. ReadRecording sets the version
    // (never 0 in a valid file) once the header has passed its checks.
    if (!rec && info.format_version == 0) return Fail(cmd, rec.status());
    std::printf("%s: format version %u, %llu bytes\n", path.c_str(), info.format_version,
                static_cast<unsigned long long>(info.file_bytes));
    if (rec) {
      const auto& h = rec->header;
      std::printf("  created_unix_us %lld, source '%s', sequence %llu, result_id %llu\n",
                  static_cast<long long>(h.created_unix_us()), h.source().c_str(),
                  static_cast<unsigned long long>(h.sequence()),
                  static_cast<unsigned long long>(h.result_id()));
      std::printf("  software '%s', host '%s'\n", h.software_version().c_str(), h.host().c_str());
      for (const auto& [k, v] : h.versions())
        std::printf("  version %s = %s\n", k.c_str(), v.c_str());
    }
    std::printf("  frame  type            offset      bytes  crc32c\n");
    for (size_t i = 0; i < info.frames.size(); ++i) {
      const auto& f = info.frames[i];
      std::printf("  %5zu  %-14s %7llu %10u  0x%08x\n", i + 1,
                  record::FrameTypeName(f.type).c_str(), static_cast<unsigned long long>(f.offset),
                  f.length, f.crc);
    }
    if (!rec) return Fail(cmd, rec.status());
    std::printf("  scan %u x %u, %d detection parameters, result: %s, %d boxes%s%s\n",
                rec->scan.rows(), rec->scan.cols(), static_cast<int>(rec->detect_params.size()),
                rec->has_result ? rec->result.status_code().c_str() : "none",
                rec->has_result ? rec->result.boxes_size() : 0,
                rec->has_raw
                    ? (", " + std::to_string(rec->raw.telegrams_size()) + " raw telegrams").c_str()
                    : "",
                rec->ground_truth_json.empty() ? "" : ", ground truth");
    std::printf("  checksums OK: %zu frames and the whole file (0x%08x)\n", info.frames.size(),
                info.file_crc);
  }
  return kExitOk;
}

}  // namespace stevedore::cli
