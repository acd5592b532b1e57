// stevedore: the command-line tool. A thin dispatcher; each subcommand lives in cmd_*.cpp.

#include <cstdio>
#include <string>

#include "apps/common/scan_heap.hpp"
#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "apps/stevedore/segmenters_exec.hpp"

namespace {

/// In the sibling executable: see apps/stevedore/segmenters_exec.hpp.
int RunSegment(int argc, char** argv) {
  return stevedore::cli::RunInSegmentersBinary("segment", argc, argv);
}

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"demo", stevedore::cli::RunDemo,
     "the main job on the default scene: simulate, detect, score, write the pictures"},
    {"simulate", stevedore::cli::RunSimulate,
     "simulate an LMS4000 container scan with ground truth (--list for the scenes)"},
    {"detect", stevedore::cli::RunDetect, "find the visible cartons of a PLY/PCD scan"},
    {"eval", stevedore::cli::RunEval, "score detection on simulated scenes against ground truth"},
    {"segment", RunSegment, "run a plane segmenter on a scan (--list for methods)"},
    {"info", stevedore::cli::RunInfo, "load a PLY/PCD scan and print what it holds"},
    {"lms4000-decode", stevedore::cli::RunLms4000Decode, "decode LMDscandata of a capture"},
    {"lms4000-emulator", stevedore::cli::RunLms4000Emulator, "serve a simulated LMS4000 on TCP"},
    {"plc-map", stevedore::cli::RunPlcMap,
     "print the PLC Modbus register map (--json, --markdown)"},
    {"plc-sim", stevedore::cli::RunPlcSim, "act as the PLC: trigger, wait, page through results"},
    {"replay", stevedore::cli::RunReplay,
     "detect recordings and scans again: report, metrics, --compare to gate a change"},
    {"record-info", stevedore::cli::RunRecordInfo, "check a recording and list its frames"},
};

void PrintUsage(std::FILE* out) {
  std::fprintf(out, "usage: stevedore <command> [options]\n\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-16s %s\n", c.name, c.summary);
  std::fprintf(out, "  %-16s %s\n", "help [COMMAND]", "this list, or what COMMAND does");
  std::fprintf(out,
               "\n'stevedore <command> --help' describes a command; 'stevedore --version' prints "
               "the version.\nExit codes: 0 success, 2 bad usage or input (one line on stderr), "
               "1 internal failure;\nreplay --compare: 3 when results changed.\n");
}

}  // namespace

int main(int argc, char** argv) {
  stevedore::ConfigureScanHeap();  // scan buffers in one huge-page heap (apps/common/scan_heap.hpp)
  if (argc < 2) {
    PrintUsage(stderr);
    return stevedore::cli::kExitUsage;
  }
  const std::string first = argv[1];
  if (first == "--version") {
    std::printf("stevedore %s\n", STEVEDORE_VERSION);
    return stevedore::cli::kExitOk;
  }
  if (first == "--help" || first == "-h" || first == "help") {
    // 'stevedore help COMMAND' is 'stevedore COMMAND --help'.
    if (first == "help" && argc == 3) {
      char help_flag[] = "--help";
      char* help_argv[] = {help_flag, nullptr};
      for (const auto& c : kCommands)
        if (std::string(argv[2]) == c.name) return c.run(1, help_argv);
      std::fprintf(stderr, "stevedore help: unknown command '%s'\n", argv[2]);
      return stevedore::cli::kExitUsage;
    }
    PrintUsage(stdout);
    return stevedore::cli::kExitOk;
  }
  for (const auto& c : kCommands)
    if (std::string(argv[1]) == c.name) return c.run(argc - 2, argv + 2);
  std::fprintf(stderr, "stevedore: unknown command '%s' (see stevedore --help)\n", argv[1]);
  return stevedore::cli::kExitUsage;
}
