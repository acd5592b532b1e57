// stevedore lms4000-decode: decode the LMDscandata telegrams of a field capture (pcapng/pcap).
#include <cstdio>
#include <string>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "sensors/lms4000/decode.hpp"

namespace stevedore::cli {

int RunLms4000Decode(int argc, char** argv) {
  const std::string cmd = "lms4000-decode";
  Args args(argc, argv, {"help", "json"});
  if (Status s = args.CheckKnown({"help", "json"}); !s.ok()) return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf(
        "usage: stevedore lms4000-decode CAPTURE.pcapng [--json]\n"
        "  Reassembles the lidar's TCP stream (source port 2112, else the stream carrying\n"
        "  CoLa-B frames), deframes it and prints one line per LMDscandata telegram, then\n"
        "  'N telegrams, M bad checksums'. --json prints the same as one JSON document.\n");
    return kExitOk;
  }
  if (args.positionals().size() != 1)
    return FailUsage(cmd,
                     "expects exactly one capture file (usage: stevedore lms4000-decode "
                     "CAPTURE.pcapng [--json])");
  auto result = sensors::lms4000::DecodeCaptureFile(args.positionals()[0]);
  if (!result) return Fail(cmd, result.status());
  const std::string out = args.Has("json") ? sensors::lms4000::FormatDecodeJson(*result)
                                           : sensors::lms4000::FormatDecodeText(*result);
  std::fwrite(out.data(), 1, out.size(), stdout);
  return kExitOk;
}

}  // namespace stevedore::cli
