// stevedore plc-sim: acts as the PLC against a Stevedore Modbus server (or anything speaking
// docs/plc-register-map.md), for commissioning: trigger, wait for ack and done, page through
// the result, print it, acknowledge it.
#include <modbus/modbus.h>

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "plc/codec.hpp"
#include "plc/register_map.hpp"

namespace stevedore::cli {
namespace {

constexpr const char* kUsage =
    "usage: stevedore plc-sim --connect HOST:PORT [--command capture|detect-last]\n"
    "                         [--parameter-set N] [--max-objects N] [--pages] [--no-ack]\n"
    "                         [--word-order abcd|cdab] [--timeout-ms MS] [--json]\n"
    "Plays the PLC side of docs/plc-register-map.md: writes command, parameters and a new\n"
    "command_seq in one write, polls until ack_seq and done_seq show it, prints the result's\n"
    "first page (--pages: every page, via 'next page' commands) and writes result_ack_seq\n"
    "(unless --no-ack). Poses are printed in mm and deg (or quaternion). --json prints one JSON\n"
    "document with the raw register values instead. Exit 0 when the command finished ok or with\n"
    "no objects, 1 when it was rejected, failed or timed out, 2 on bad usage.\n";

/// A register of the vision block by absolute address.
uint16_t At(const std::vector<uint16_t>& v, int address) {
  return v[static_cast<size_t>(address - plc::kVisionBlockStart)];
}

class Plc {
 public:
  Plc(const std::string& host, int port, plc::WordOrder order)
      : ctx_(modbus_new_tcp(host.c_str(), port)), order_(order) {}
  ~Plc() {
    if (ctx_) {
      modbus_close(ctx_);
      modbus_free(ctx_);
    }
  }
  Status Connect() {
    if (!ctx_) return InvalidArgument("cannot create a Modbus TCP context");
    modbus_set_response_timeout(ctx_, 2, 0);
    if (modbus_connect(ctx_) != 0)
      return Status(StatusCode::kUnavailable,
                    std::string("cannot connect: ") + modbus_strerror(errno));
    return Status::Ok();
  }
  Expected<std::vector<uint16_t>> ReadVision() {
    std::vector<uint16_t> v(plc::kVisionBlockSize);
    if (modbus_read_registers(ctx_, plc::kVisionBlockStart, plc::kVisionBlockSize, v.data()) !=
        plc::kVisionBlockSize)
      return Status(StatusCode::kUnavailable,
                    std::string("read of the vision block failed: ") + modbus_strerror(errno));
    return v;
  }
  Expected<uint16_t> ReadOne(int address) {
    uint16_t v = 0;
    if (modbus_read_registers(ctx_, address, 1, &v) != 1)
      return Status(StatusCode::kUnavailable,
                    std::string("read failed: ") + modbus_strerror(errno));
    return v;
  }
  Status Write(int address, const std::vector<uint16_t>& values) {
    if (modbus_write_registers(ctx_, address, static_cast<int>(values.size()), values.data()) !=
        static_cast<int>(values.size()))
      return Status(StatusCode::kUnavailable,
                    std::string("write failed: ") + modbus_strerror(errno));
    return Status::Ok();
  }
  /// Polls (1 ms apart, like a fast PLC cycle) until pred(block) or the deadline.
  template <typename Pred>
  Expected<std::vector<uint16_t>> PollUntil(Pred pred, int timeout_ms, const char* what) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      auto v = ReadVision();
      if (!v) return v.status();
      if (pred(*v)) return v;
      if (std::chrono::steady_clock::now() > deadline)
        return Status(StatusCode::kDeadlineExceeded, std::string("timed out after ") +
                                                         std::to_string(timeout_ms) +
                                                         " ms waiting for " + what);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  plc::WordOrder order() const { return order_; }

 private:
  modbus_t* ctx_;
  plc::WordOrder order_;
};

EulerConvention ConventionOf(uint16_t v) {
  switch (v) {
    case 1:
      return EulerConvention::kXyzFixed;
    case 2:
      return EulerConvention::kQuaternion;
    default:
      return EulerConvention::kZyxKukaAbc;
  }
}

nlohmann::json PageJson(const std::vector<uint16_t>& v, plc::WordOrder order) {
  nlohmann::json objects = nlohmann::json::array();
  const int n = At(v, plc::reg::kObjectsInPage);
  for (int slot = 0; slot < n && slot < plc::kObjectSlots; ++slot) {
    auto reg = [&](int off) { return &v[plc::ObjectAddress(slot, off) - plc::kVisionBlockStart]; };
    const plc::PoseSlots pose = plc::GetPose(reg(plc::reg::kObjPose), order);
    std::vector<int32_t> size;
    for (int k = 0; k < 3; ++k) size.push_back(plc::GetI32(reg(plc::reg::kObjSize) + 2 * k, order));
    nlohmann::json o = {{"rank", *reg(plc::reg::kObjRank)},
                        {"label", *reg(plc::reg::kObjLabel)},
                        {"score", *reg(plc::reg::kObjScore) / 1e4},
                        {"flags", *reg(plc::reg::kObjFlags)},
                        {"pose_slots", std::vector<int32_t>(pose.begin(), pose.end())},
                        {"size_um", size}};
    objects.push_back(o);
  }
  return objects;
}

void PrintPage(const std::vector<uint16_t>& v, plc::WordOrder order) {
  const EulerConvention conv = ConventionOf(At(v, plc::reg::kOrientation));
  std::printf("page %u: %u objects, %u remaining\n", At(v, plc::reg::kPageIndex),
              At(v, plc::reg::kObjectsInPage), At(v, plc::reg::kObjectsRemaining));
  for (const auto& o : PageJson(v, order)) {
    const std::vector<int32_t> p = o["pose_slots"];
    const std::vector<int32_t> s = o["size_um"];
    std::printf("  rank %d label %d score %.4f flags 0x%04x pos [%.3f %.3f %.3f] mm ",
                o["rank"].get<int>(), o["label"].get<int>(), o["score"].get<double>(),
                o["flags"].get<int>(), p[0] / 1e3, p[1] / 1e3, p[2] / 1e3);
    if (conv == EulerConvention::kQuaternion)
      std::printf("q [%.6f %.6f %.6f %.6f]", p[3] / 1e6, p[4] / 1e6, p[5] / 1e6, p[6] / 1e6);
    else
      std::printf("%s [%.3f %.3f %.3f] deg", conv == EulerConvention::kZyxKukaAbc ? "abc" : "rpy",
                  p[3] / 1e3, p[4] / 1e3, p[5] / 1e3);
    std::printf(" size [%.3f %.3f %.3f] mm\n", s[0] / 1e3, s[1] / 1e3, s[2] / 1e3);
  }
}

}  // namespace

int RunPlcSim(int argc, char** argv) {
  const std::string cmd = "plc-sim";
  const std::vector<std::string> switches = {"help", "pages", "no-ack", "json"};
  Args args(argc, argv, switches);
  if (auto done = StartCommand(cmd, args,
                               {"help", "pages", "no-ack", "json", "connect", "command",
                                "parameter-set", "max-objects", "word-order", "timeout-ms"},
                               kUsage))
    return *done;
  const auto connect = args.Get("connect");
  if (!connect) return FailUsage(cmd, "--connect HOST:PORT is required");
  const size_t colon = connect->rfind(':');
  if (colon == std::string::npos || colon == 0)
    return FailUsage(cmd, "--connect '" + *connect + "', must be HOST:PORT");
  const std::string host = connect->substr(0, colon);
  int port = -1;
  try {
    port = std::stoi(connect->substr(colon + 1));
  } catch (...) {
  }
  if (port < 1 || port > 65535) return FailUsage(cmd, "--connect: port must be in 1..65535");
  const std::string command = args.GetOr("command", "capture");
  plc::Command code;
  if (command == "capture")
    code = plc::Command::kCaptureDetect;
  else if (command == "detect-last")
    code = plc::Command::kDetectLast;
  else
    return FailUsage(cmd, "--command '" + command + "', must be capture or detect-last");
  auto param = args.GetInt("parameter-set", 0);
  if (!param) return Fail(cmd, param.status());
  auto max_objects = args.GetInt("max-objects", 0);
  if (!max_objects) return Fail(cmd, max_objects.status());
  if (*param < 0 || *param > 65535 || *max_objects < 0 || *max_objects > 65535)
    return FailUsage(cmd, "--parameter-set and --max-objects must be in 0..65535");
  auto order = plc::ParseWordOrder(args.GetOr("word-order", "abcd"));
  if (!order) return Fail(cmd, order.status());
  auto timeout = args.GetInt("timeout-ms", 10000);
  if (!timeout) return Fail(cmd, timeout.status());
  if (*timeout < 1) return FailUsage(cmd, "--timeout-ms must be >= 1");
  const bool json = args.Has("json");
  const int to = static_cast<int>(*timeout);

  Plc plc(host, port, *order);
  auto fail = [&](const Status& s) {
    std::fprintf(stderr, "stevedore plc-sim: %s\n", s.ToString().c_str());
    return kExitInternal;
  };
  if (Status s = plc.Connect(); !s.ok()) return fail(s);
  auto first = plc.ReadVision();
  if (!first) return fail(first.status());
  if (At(*first, plc::reg::kInterfaceVersionReg) != plc::kInterfaceVersion)
    return fail(FailedPrecondition("server speaks interface_version " +
                                   std::to_string(At(*first, plc::reg::kInterfaceVersionReg)) +
                                   ", this tool " + std::to_string(plc::kInterfaceVersion)));
  // A new seq: one past what the command_seq register holds, so it is a change whatever an
  // earlier PLC left there.
  auto current = plc.ReadOne(plc::reg::kCommandSeq);
  if (!current) return fail(current.status());
  uint16_t seq = static_cast<uint16_t>(*current + 1);
  nlohmann::json out = {{"seq", seq}};

  if (Status s = plc.Write(plc::reg::kCommandCode,
                           {static_cast<uint16_t>(code), seq, static_cast<uint16_t>(*param), 0,
                            static_cast<uint16_t>(*max_objects)});
      !s.ok())
    return fail(s);
  bool saw_busy = false;
  auto acked = plc.PollUntil(
      [&](const std::vector<uint16_t>& v) {
        saw_busy |= (At(v, plc::reg::kStatusBits) & plc::status_bit::kBusy) != 0;
        return At(v, plc::reg::kAckSeq) == seq;
      },
      to, "ack_seq");
  if (!acked) return fail(acked.status());
  const auto code_name = [](uint16_t c) {
    return std::string(plc::ResultCodeName(static_cast<plc::ResultCode>(c)));
  };
  if (At(*acked, plc::reg::kStatusBits) & plc::status_bit::kNack) {
    const std::string reason = code_name(At(*acked, plc::reg::kResultCode));
    if (json) {
      out["nack"] = reason;
      std::printf("%s\n", out.dump(2).c_str());
    } else {
      std::printf("plc-sim: command %u rejected (nack): %s\n", seq, reason.c_str());
    }
    return kExitInternal;
  }
  if (!json) std::printf("plc-sim: ack seq %u\n", seq);
  auto done = plc.PollUntil(
      [&](const std::vector<uint16_t>& v) {
        saw_busy |= (At(v, plc::reg::kStatusBits) & plc::status_bit::kBusy) != 0;
        return At(v, plc::reg::kDoneSeq) == seq;
      },
      to, "done_seq");
  if (!done) return fail(done.status());
  const std::vector<uint16_t>& d = *done;
  const uint16_t rc = At(d, plc::reg::kResultCode);
  const uint16_t result_seq = At(d, plc::reg::kResultSeq);
  const uint32_t processing_us =
      plc::GetU32(&d[plc::reg::kProcessingTimeUs - plc::kVisionBlockStart], *order);
  const uint32_t result_id = plc::GetU32(&d[plc::reg::kResultId - plc::kVisionBlockStart], *order);
  const auto conv = ConventionOf(At(d, plc::reg::kOrientation));
  const auto frame = static_cast<plc::Frame>(At(d, plc::reg::kFrame));
  out["saw_busy"] = saw_busy;
  out["result_code"] = code_name(rc);
  out["result_seq"] = result_seq;
  out["result_id"] = result_id;
  out["object_count"] = At(d, plc::reg::kObjectCount);
  out["processing_time_us"] = processing_us;
  out["orientation"] = EulerConventionName(conv);
  out["frame"] = plc::FrameName(frame);
  if (!json)
    std::printf(
        "plc-sim: done seq %u: %s, result %u (id %u), %u objects, %.1f ms, frame %s, "
        "orientation %s\n",
        seq, code_name(rc).c_str(), result_seq, result_id, At(d, plc::reg::kObjectCount),
        processing_us / 1e3, plc::FrameName(frame), EulerConventionName(conv));
  const bool ok = plc::IsResultCode(static_cast<plc::ResultCode>(rc));
  if (!ok) {
    if (json) std::printf("%s\n", out.dump(2).c_str());
    return kExitInternal;
  }
  nlohmann::json objects = nlohmann::json::array();
  std::vector<uint16_t> page = d;
  for (;;) {
    if (At(page, plc::reg::kResultSeq) != result_seq)
      return fail(FailedPrecondition("result_seq changed while paging (a new result replaced it)"));
    if (json)
      for (auto& o : PageJson(page, *order)) objects.push_back(o);
    else
      PrintPage(page, *order);
    if (!args.Has("pages") || At(page, plc::reg::kObjectsRemaining) == 0) break;
    ++seq;
    if (Status s = plc.Write(plc::reg::kCommandCode,
                             {static_cast<uint16_t>(plc::Command::kNextPage), seq});
        !s.ok())
      return fail(s);
    auto next = plc.PollUntil(
        [&](const std::vector<uint16_t>& v) { return At(v, plc::reg::kAckSeq) == seq; }, to,
        "ack_seq of next page");
    if (!next) return fail(next.status());
    if (At(*next, plc::reg::kStatusBits) & plc::status_bit::kNack)
      return fail(
          FailedPrecondition("next page rejected: " + code_name(At(*next, plc::reg::kResultCode))));
    auto paged = plc.PollUntil(
        [&](const std::vector<uint16_t>& v) { return At(v, plc::reg::kDoneSeq) == seq; }, to,
        "done_seq of next page");
    if (!paged) return fail(paged.status());
    page = *paged;
  }
  out["objects"] = objects;
  if (!args.Has("no-ack") && result_seq != 0) {
    if (Status s = plc.Write(plc::reg::kResultAckSeq, {result_seq}); !s.ok()) return fail(s);
    auto cleared = plc.PollUntil(
        [&](const std::vector<uint16_t>& v) {
          return At(v, plc::reg::kResultSeq) != result_seq ||
                 !(At(v, plc::reg::kStatusBits) & plc::status_bit::kResultValid);
        },
        to, "result_valid to clear after the ack");
    if (!cleared) return fail(cleared.status());
    out["acked"] = true;
    if (!json) std::printf("plc-sim: acked result %u\n", result_seq);
  }
  if (json) std::printf("%s\n", out.dump(2).c_str());
  return kExitOk;
}

}  // namespace stevedore::cli
