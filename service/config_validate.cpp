// Checks of the cell configuration: first every row's range (the tables of config_fields.cpp
// and vision/detect/detect_params.hpp), then the rules between fields of one section.

#include <arpa/inet.h>
#include <netinet/in.h>

#include <charconv>

#include "plc/codec.hpp"
#include "service/config.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore::service {

Status ParseHostPort(const std::string& text,
                     const std::string& field,
                     std::string& host,
                     int& port) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    return InvalidArgument(field + " = '" + text + "' is not HOST:PORT");
  }
  host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  int p = -1;
  const std::string port_text = text.substr(colon + 1);
  auto [ptr, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), p);
  if (ec != std::errc() || ptr != port_text.data() + port_text.size() || p < 0 || p > 65535) {
    return InvalidArgument(field + " = '" + text + "': port must be 0..65535");
  }
  port = p;
  return {};
}

bool IsLoopbackHost(const std::string& host) {
  // An address, parsed: a prefix test let "127.0.0.1.example.com" (any name) through.
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, host.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return host == "localhost";
}

plc::Frame PlcPoseFrame(const CellConfig& config) {
  switch (config.plc.frame) {
    case PlcFrame::kRobotBase:
      return plc::Frame::kRobotBase;
    case PlcFrame::kSensor:
      return plc::Frame::kSensor;
    case PlcFrame::kAuto:
      break;
  }
  return config.detect.calibration.enabled ? plc::Frame::kRobotBase : plc::Frame::kSensor;
}

Expected<plc::ModbusServerConfig> PlcServerConfig(const CellConfig& config) {
  plc::ModbusServerConfig m = config.plc.server;
  m.handshake.frame = PlcPoseFrame(config);
  if (Status s = plc::SetListenAddress(config.plc.listen, &m); !s.ok())
    return InvalidArgument("plc.listen: " + s.message());
  // The bridge names its fields "modbus.x" / "handshake.x": ours are plc.x.
  if (Status s = m.Validate(); !s.ok()) return InvalidArgument("plc: " + s.message());
  return m;
}

Expected<plc::ModbusPushConfig> PushClientConfig(const CellConfig& config) {
  const PlcConfig& p = config.plc;
  plc::ModbusServerConfig parsed;  // reuses its HOST:PORT parser
  if (Status s = plc::SetListenAddress(p.push, &parsed); !s.ok() || parsed.listen_port == 0) {
    return InvalidArgument("plc.push = '" + p.push + "' is not HOST:PORT of the PLC");
  }
  plc::ModbusPushConfig c = p.push_client;
  c.plc_host = parsed.listen_host;
  c.plc_port = parsed.listen_port;
  c.handshake = p.server.handshake;
  c.handshake.frame = PlcPoseFrame(config);
  c.sensor_poll_ms = p.server.sensor_poll_ms;
  if (Status s = c.Validate(); !s.ok()) return s;
  return c;
}

Status ServerConfig::Validate() const {
  if (Status s = CheckParams(ServerParamTable(), *this, "server."); !s.ok()) return s;
  std::string host;
  int port = 0;
  if (Status s = ParseHostPort(listen, "server.listen", host, port); !s.ok()) return s;
  if (!IsLoopbackHost(host) && !tls.enabled() && !allow_insecure_remote) {
    return FailedPrecondition("server.listen = '" + listen +
                              "' is not loopback: configure server.tls.cert_pem/key_pem, or set "
                              "server.allow_insecure_remote: true to serve plaintext there");
  }
  if (tls.enabled() && tls.key_pem.empty()) {
    return InvalidArgument("server.tls.key_pem is empty but server.tls.cert_pem is set");
  }
  if (tls.require_client_cert && tls.client_ca_pem.empty()) {
    return InvalidArgument(
        "server.tls.require_client_cert is true but server.tls.client_ca_pem is empty");
  }
  return {};
}

Status SourceConfig::Validate() const {
  if (Status s = CheckParams(SourceParamTable(), *this, "source."); !s.ok()) return s;
  const std::string kinds = "simulator:SCENE, replay:DIR or lms4000:HOST:PORT";
  const size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  if (colon == std::string::npos || colon + 1 == spec.size() ||
      (kind != "simulator" && kind != "replay" && kind != "lms4000")) {
    return InvalidArgument("source.spec = '" + spec + "' is not one of " + kinds);
  }
  if (kind == "lms4000") {
    std::string host;
    int port = 0;
    if (Status s = ParseHostPort(spec.substr(colon + 1), "source.spec (lms4000)", host, port);
        !s.ok()) {
      return s;
    }
    sensors::lms4000::Lms4000DriverParams d = driver;
    d.host = host;
    d.port = static_cast<uint16_t>(port);
    if (port == 0) return InvalidArgument("source.spec = '" + spec + "': the port must be >= 1");
    if (Status s = d.Validate(); !s.ok()) return InvalidArgument("source.lms4000: " + s.message());
    if (Status s = sweep.Validate(); !s.ok())
      return InvalidArgument("source.sweep: " + s.message());
  }
  return {};
}

Status OutputConfig::Validate() const {
  auto conv = ParseEulerConvention(euler_convention);
  if (!conv.ok() || conv.value() == EulerConvention::kQuaternion) {
    return InvalidArgument("output.euler_convention = '" + euler_convention +
                           "' is not one of zyx_kuka_abc|xyz_fixed");
  }
  return {};
}

namespace {

// The first word of a message, which names the field ("server.workers = 0, ...").
std::string FirstWord(const std::string& message) {
  return message.substr(0, message.find_first_of(" :'"));
}

// The field a message names: its first word when that is a dotted name, else `fallback`.
std::string FieldOf(const std::string& message, const std::string& fallback) {
  const std::string first = FirstWord(message);
  return first.find('.') == std::string::npos ? fallback : first;
}

}  // namespace

std::vector<FieldError> CheckConfig(const CellConfig& c) {
  // Every out-of-range row first, each with its field; a section's own rules between fields
  // run only when its rows are in range (they would repeat the same error otherwise).
  std::vector<FieldError> errors = CheckAllParams(CellParamTable(), c);
  auto section_clean = [&](const std::string& section) {
    for (const FieldError& e : errors)
      if (e.field.rfind(section + ".", 0) == 0) return false;
    return true;
  };
  auto add = [&](const std::string& section, const Status& s) {
    if (!s.ok()) errors.push_back({FieldOf(s.message(), section), s.message()});
  };
  if (section_clean("server")) add("server", c.server.Validate());
  if (section_clean("source")) add("source", c.source.Validate());
  add("output", c.output.Validate());
  if (c.log_level != "debug" && c.log_level != "info" && c.log_level != "warning" &&
      c.log_level != "error") {
    errors.push_back(
        {"log_level", "log_level = '" + c.log_level + "' is not one of debug|info|warning|error"});
  }
  if (section_clean("plc") && !c.plc.push.empty()) {
    auto push = PushClientConfig(c);
    if (!push.ok()) errors.push_back({"plc.push", "plc: " + push.status().message()});
  }
  if (section_clean("plc") && !c.plc.listen.empty()) {
    auto server = PlcServerConfig(c);
    if (!server.ok()) errors.push_back({"plc", server.status().message()});
  }
  // Every PLC cycle would end "not calibrated, 0 objects": refused instead. Only when a bridge
  // is configured, so that a file prepared for a cell can be checked before its calibration.
  if ((!c.plc.listen.empty() || !c.plc.push.empty()) && c.plc.frame == PlcFrame::kRobotBase &&
      !c.detect.calibration.enabled) {
    errors.push_back({"plc.frame",
                      "plc.frame = robot_base needs detect.calibration.enabled = true (or "
                      "plc.frame: sensor, or auto to follow the calibration)"});
  }
  if (section_clean("recording") && !c.recording.dir.empty()) {
    if (Status s = c.recording.Validate(); !s.ok())
      errors.push_back({"recording", "recording: " + s.message()});
  }
  const std::vector<ParamError> detect = CheckAllParams(DetectParamTable(), c.detect, "detect.");
  errors.insert(errors.end(), detect.begin(), detect.end());
  if (detect.empty()) {
    if (Status s = c.detect.Validate(); !s.ok())
      errors.push_back({"detect." + FirstWord(s.message()), "detect." + s.message()});
  }
  for (const auto& [name, assignments] : c.parameter_sets) {
    DetectParams p = c.detect;
    if (Status s = ApplyDetectOverrides(p, assignments); !s.ok()) {
      errors.push_back({"parameter_sets." + name + "." + FirstWord(s.message()),
                        "parameter_sets." + name + ": " + s.message()});
    }
  }
  return errors;
}

Status CellConfig::Validate() const {
  // The sections' own statuses first, so their codes (FAILED_PRECONDITION for plaintext on a
  // public address) survive.
  for (const Status& s : {server.Validate(), source.Validate(), output.Validate()}) {
    if (!s.ok()) return s;
  }
  const std::vector<FieldError> errors = CheckConfig(*this);
  if (errors.empty()) return {};
  return InvalidArgument(errors.front().message);
}

Expected<DetectParams> CellConfig::ParamsFor(const std::string& parameter_set) const {
  if (parameter_set.empty()) return detect;
  auto it = parameter_sets.find(parameter_set);
  if (it == parameter_sets.end()) {
    std::string known;
    for (const auto& [name, _] : parameter_sets) known += (known.empty() ? "" : ", ") + name;
    return NotFound("parameter_set '" + parameter_set +
                    "' is not configured (known: " + (known.empty() ? "none" : known) + ")");
  }
  DetectParams p = detect;
  if (Status s = ApplyDetectOverrides(p, it->second); !s.ok()) {
    return InvalidArgument("parameter_sets." + parameter_set + ": " + s.message());
  }
  return p;
}

}  // namespace stevedore::service
