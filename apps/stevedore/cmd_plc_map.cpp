// stevedore plc-map: the PLC register map (plc/register_map.hpp) as JSON for tools and PLC tag
// lists, or as the Markdown table of docs/plc-register-map.md.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "plc/register_map.hpp"

namespace stevedore::cli {
namespace {

constexpr const char* kUsage =
    "usage: stevedore plc-map (--json | --markdown)\n"
    "Prints the PLC register map (Modbus holding registers, 0-based: 40001 = 0):\n"
    "  --json      {interface_version, register_count, entries: [{address, name, type,\n"
    "              registers, unit, scale, access, description}]}\n"
    "  --markdown  the table of docs/plc-register-map.md\n";

std::string FormatScale(double scale) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", scale);
  return buf;
}

std::string Markdown() {
  std::string out =
      "| Address | PLC (4xxxx) | Name | Type | Regs | Unit | Scale | Access | "
      "Description |\n|---:|---:|---|---|---:|---|---:|---|---|\n";
  for (const plc::RegisterEntry& e : plc::RegisterMap()) {
    const int n = plc::RegisterCount(e.type);
    const std::string range =
        n == 1 ? std::to_string(e.address)
               : std::to_string(e.address) + "-" + std::to_string(e.address + n - 1);
    std::string desc = e.description;
    for (size_t p = desc.find('|'); p != std::string::npos; p = desc.find('|', p + 2))
      desc.replace(p, 1, "\\|");
    std::string unit = e.unit;
    for (size_t p = unit.find('|'); p != std::string::npos; p = unit.find('|', p + 2))
      unit.replace(p, 1, "\\|");
    out += "| " + range + " | " + std::to_string(40001 + e.address) + " | `" + e.name + "` | " +
           plc::RegTypeName(e.type) + " | " + std::to_string(n) + " | " + unit + " | " +
           FormatScale(e.scale) + " | " + plc::AccessName(e.access) + " | " + desc + " |\n";
  }
  return out;
}

nlohmann::json Json() {
  nlohmann::json entries = nlohmann::json::array();
  for (const plc::RegisterEntry& e : plc::RegisterMap())
    entries.push_back({{"address", e.address},
                       {"name", e.name},
                       {"type", plc::RegTypeName(e.type)},
                       {"registers", plc::RegisterCount(e.type)},
                       {"unit", e.unit},
                       {"scale", e.scale},
                       {"access", plc::AccessName(e.access)},
                       {"description", e.description}});
  return {{"interface_version", plc::kInterfaceVersion},
          {"register_count", plc::kRegisterCount},
          {"plc_block", {{"start", plc::kPlcBlockStart}, {"size", plc::kPlcBlockSize}}},
          {"vision_block", {{"start", plc::kVisionBlockStart}, {"size", plc::kVisionBlockSize}}},
          {"entries", entries}};
}

}  // namespace

int RunPlcMap(int argc, char** argv) {
  const std::string cmd = "plc-map";
  Args args(argc, argv, {"help", "json", "markdown"});
  if (Status s = args.CheckKnown({"help", "json", "markdown"}); !s.ok()) return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  if (!args.positionals().empty())
    return FailUsage(cmd, "unexpected argument '" + args.positionals()[0] + "'");
  if (args.Has("json") == args.Has("markdown"))
    return FailUsage(cmd, "give exactly one of --json, --markdown");
  if (args.Has("json"))
    std::printf("%s\n", Json().dump(2).c_str());
  else
    std::printf("%s", Markdown().c_str());
  return kExitOk;
}

}  // namespace stevedore::cli
