#pragma once
// The PLC handshake as a state machine over register images, with no sockets and no threads, so
// every rule below is testable with explicit times. The Modbus server (and the push client) own
// one Handshake under a lock and feed it the PLC block after every PLC write.
//
// Rules (docs/plc-register-map.md says the same for PLC programmers):
// - A command is triggered by a change of command_seq (any new value, so 65535 -> 0 is a
//   change); code and parameters are read from the same image. The server's PLC block starts all
//   zero; the push client adopts the PLC's block as seen on connect (AdoptPlcBlock), so a
//   bridge restart does not replay the PLC's last command.
// - Accepted: ack_seq = seq, ack bit. Capture/detect/select run on the worker (state busy) and
//   finish with done_seq = seq and result_code; paging and clear finish at once.
// - Rejected (unknown code: unknown_command; while busy: busy and the overrun bit; paging
//   outside the result: bad_parameter): ack_seq = seq, nack bit, result_code = the reason;
//   done_seq and the result block stay as they were, a running command is not disturbed.
// - result_seq numbers results 1..65535, then 1 again (0 = no result). A capture that fails
//   leaves no result (result_seq 0); a capture that finds nothing is a valid, empty result.
// - result_ack_seq == result_seq: result_valid cleared, overrun cleared, state ready.
// - plc_heartbeat unchanged for watchdog_ms: watchdog-lost bit; it only raises the flag, it never
//   stops a command or the server, and clears on the next change.
// - A PLC that disconnects mid-command changes nothing: the command finishes, its result stays
//   in the block for the next connection to read.

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>

#include "plc/backend.hpp"
#include "plc/codec.hpp"
#include "plc/register_map.hpp"

namespace stevedore::plc {

struct HandshakeConfig {
  WordOrder word_order = WordOrder::kAbcd;  ///< 32-bit word order on the wire (abcd / cdab)
  EulerConvention orientation = EulerConvention::kZyxKukaAbc;  ///< orientation in the pose slots
  Frame frame = Frame::kRobotBase;      ///< frame the backend's poses are in (shown in `frame`)
  int objects_per_page = kObjectSlots;  ///< objects per page, 1..4 (1 = Pickit-style next object)
  int watchdog_ms = 3000;         ///< plc_heartbeat timeout [ms], 0 = watchdog off; 100..600000
  int heartbeat_period_ms = 500;  ///< vision_heartbeat increment period [ms], 10..1000 (>= 1 Hz)
  /// "handshake.objects_per_page = 0, must be in 1..4" for the first bad field.
  Status Validate() const;
};

/// A command for the worker thread.
struct Work {
  Command command = Command::kNone;
  uint16_t seq = 0;
  int parameter_set = 0;
  int max_objects = 0;  ///< 0 = no limit
};

class Handshake {
 public:
  using Clock = std::chrono::steady_clock;
  using VisionBlock = std::array<uint16_t, kVisionBlockSize>;

  /// `config` must validate.
  Handshake(const HandshakeConfig& config, Clock::time_point now);

  /// The PLC block (kPlcBlockSize registers from address 0) after a PLC write. Returns the work
  /// to run when a backend command was accepted.
  std::optional<Work> OnPlcBlock(const uint16_t* plc, Clock::time_point now);
  /// Takes `plc` as seen without acting on it (push mode, on connect).
  void AdoptPlcBlock(const uint16_t* plc);
  /// The worker finished `work`; for kSelectParameterSet `result.code` alone matters.
  void OnWorkDone(const Work& work, PlcResult result, Clock::time_point now);
  /// Shows a result not asked for by a command (the service mirroring a gRPC result); acks and
  /// done_seq are untouched.
  void Publish(PlcResult result, Clock::time_point now);
  /// Heartbeat, watchdog, result age. Call often (the server: every loop and before each read).
  void Tick(Clock::time_point now);
  void SetSensorOk(bool ok);
  /// The service is stopping: commands that need the backend (capture, detect last, select
  /// parameter set) are refused from now on with NACK + shutting_down; paging and clearing
  /// still work, so the PLC can read the last result. Irreversible.
  void RefuseBackendCommands() { refuse_backend_ = true; }

  /// The vision -> PLC block, kVisionBlockSize registers from kVisionBlockStart.
  const VisionBlock& vision() const { return vision_; }
  /// One register of the vision block by absolute address.
  uint16_t Register(int address) const { return vision_[address - kVisionBlockStart]; }
  bool busy() const { return busy_; }
  bool watchdog_lost() const { return watchdog_lost_; }
  /// The robot pose latched with the last accepted backend command (robot_pose_valid != 0).
  std::optional<PoseSlots> latched_robot_pose() const { return latched_robot_pose_; }

 private:
  void Nack(uint16_t seq, ResultCode reason);
  void Ack(uint16_t seq);
  void Done(uint16_t seq, ResultCode code);
  void SetResult(PlcResult result, Clock::time_point now);
  void ClearResult();
  int PageCount() const;
  void WritePage();
  void WriteHeader();

  HandshakeConfig config_;
  VisionBlock vision_{};
  // What the PLC wrote last.
  uint16_t last_command_seq_ = 0;
  uint16_t last_heartbeat_ = 0;
  uint16_t last_result_ack_ = 0;
  Clock::time_point heartbeat_changed_;
  bool watchdog_lost_ = false;
  // Bridge state.
  bool busy_ = false;
  bool refuse_backend_ = false;
  bool ack_ = false;
  bool nack_ = false;
  bool error_ = false;
  bool overrun_ = false;
  bool sensor_ok_ = false;
  bool result_valid_ = false;
  State done_state_ = State::kReady;
  uint16_t ack_seq_ = 0;
  uint16_t done_seq_ = 0;
  ResultCode result_code_ = ResultCode::kNone;
  uint16_t result_seq_ = 0;
  uint16_t result_counter_ = 0;
  int active_parameter_set_ = 0;
  PlcResult result_;
  Clock::time_point result_time_;
  int page_ = 0;
  uint16_t heartbeat_ = 0;
  Clock::time_point heartbeat_time_;
  Clock::time_point now_;
  std::optional<PoseSlots> latched_robot_pose_;
};

}  // namespace stevedore::plc
