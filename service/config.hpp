#pragma once
// The cell configuration of `stevedored`: one YAML file (docs/configuration.md). Every field
// has its default in the structs below and one row in a parameter table (core/param_table.hpp;
// detection parameters: vision/detect/detect_params.hpp), which names, parses, range-checks,
// writes and documents it (docs/parameters.md); a file overrides only what it names, and an
// unknown or malformed key is an error naming the key and its line.
//
// config_fields.cpp holds the tables, config_yaml.cpp the reader and writer,
// config_validate.cpp the checks.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "plc/modbus_push_client.hpp"
#include "plc/modbus_server.hpp"
#include "record/recorder.hpp"
#include "sensors/lms4000/driver.hpp"
#include "sensors/lms4000/sweep.hpp"
#include "vision/detect/detect.hpp"

namespace stevedore::service {

struct TlsConfig {
  std::string cert_pem;              ///< server certificate chain file; "" = no TLS
  std::string key_pem;               ///< its private key file
  std::string client_ca_pem;         ///< CA bundle for client certificates; "" = none
  bool require_client_cert = false;  ///< mutual TLS: refuse clients without a valid cert
  bool enabled() const { return !cert_pem.empty(); }
};

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";  ///< gRPC HOST:PORT; port 0 = any free port
  bool allow_insecure_remote = false;  ///< plaintext on a non-loopback address (else TLS needed)
  int max_message_mb = 64;             ///< largest gRPC message either way [MiB]; an inline
                                       ///< 1.1 M-point scan is ~18 MB; [1, 1024]
  int max_points = 4'000'000;          ///< largest scan accepted (inline or uploaded); [1, 2^28]
  int upload_ttl_s = 300;              ///< an uploaded scan is kept this long [s]; [1, 86400]
  int max_uploads = 8;                 ///< uploads kept at once (each up to max_points); [1, 256]
  /// Uploads being received at once, and from one client host; beyond: RESOURCE_EXHAUSTED.
  /// Their memory is what has arrived, at most max_points each; [1, 256]
  int max_upload_streams = 8;
  int max_upload_streams_per_peer = 4;
  int upload_stall_s = 10;  ///< an upload with no chunk for this long is dropped [s];
                            ///< [1, 3600]
  /// WatchResults streams open at once, and from one client host; beyond: RESOURCE_EXHAUSTED.
  /// Each holds a server thread; [1, 256]
  int max_watch_streams = 32;
  int max_watch_streams_per_peer = 8;
  int workers = 1;           ///< detections run at once (each uses both cores); [1, 16]
  int queue_depth = 4;       ///< detections waiting beyond that: RESOURCE_EXHAUSTED
                             ///< when full; [0, 256]
  int result_history = 32;   ///< results kept for GetResult; [1, 10000]
  int watch_buffer = 16;     ///< results buffered per slow WatchResults subscriber
                             ///< before the oldest is dropped; [1, 1000]
  int shutdown_grace_s = 5;  ///< on SIGTERM, running calls get this long to finish
                             ///< before they are cancelled [s]; [0, 600]
  TlsConfig tls;
  Status Validate() const;
};

struct SourceConfig {
  /// Where Trigger gets scans: "simulator:SCENE" (a preset of `stevedore simulate --list`),
  /// "replay:DIR" (PLY/PCD scans in DIR, in name order, cycling), "lms4000:HOST:PORT".
  std::string spec = "simulator:default";
  uint64_t seed = 1;   ///< simulator: seed of the first scan; each trigger takes the next one
  int timeout_s = 30;  ///< acquisition deadline [s]; [1, 600]
  /// lms4000: timeouts and back-off of the driver (host and port come from `spec`).
  sensors::lms4000::Lms4000DriverParams driver;
  /// lms4000: how profiles become one sweep (axis, encoder scale, start/end, tolerance).
  sensors::lms4000::SweepParams sweep;
  /// A scan whose completeness is measured (docs/api.md, "Scan completeness") is degraded, and
  /// offers no picks, when more of its profiles are missing than this share; [0, 1]. Ours: 1 %
  /// (12 of 1200 profiles) is well below the 10 % of bad checksums that miscounted the boxes
  /// of a 51-box wall by up to 7 (docs/reliability.md).
  double max_missing_fraction = 0.01;
  /// ... or when its longest run of missing profiles spans more sweep angle (tilt sweeps)
  /// [deg]; [0, 90]. Ours: 0.5 deg is 22 mm on a face 2.5 m away, a fifth of the shortest
  /// carton edge of the presets, and about 10 profiles of a 1200-profile sweep.
  double max_gap_deg = 0.5;
  /// ... or more travel (linear sweeps) [mm]; [0, 10000]. Ours: the 22 mm of max_gap_deg.
  double max_gap_mm = 22.0;
  Status Validate() const;
};

struct OutputConfig {
  std::string euler_convention = "zyx_kuka_abc";  ///< pick Euler angles: zyx_kuka_abc|xyz_fixed
  Status Validate() const;
};

/// The frame of the poses the PLC gets (`plc.frame`).
enum class PlcFrame {
  kAuto,       ///< robot_base with detect.calibration.enabled, else sensor
  kRobotBase,  ///< T_base_face; refused at start without detect.calibration.enabled
  kSensor,     ///< T_sensor_face
};

struct PlcConfig {
  std::string listen;  ///< Modbus TCP server HOST:PORT; "" = no PLC bridge
  /// The default follows the calibration, so that the default configuration (no calibration)
  /// serves poses instead of "not calibrated" on every cycle. The bridge's own
  /// `server.handshake.frame` is ignored: PlcPoseFrame() resolves this one into it.
  PlcFrame frame = PlcFrame::kAuto;
  /// Bridge settings (word order, orientation convention, page size, watchdog, connection
  /// limits); listen_host/listen_port come from `listen`, the frame from `frame`.
  plc::ModbusServerConfig server;
  /// Push mode, for PLCs that cannot poll: HOST:PORT of the PLC's own Modbus server; ""
  /// = off. Stevedore then reads the command block from and writes the result block into the
  /// PLC's registers (addresses and timing below; handshake settings shared with the server).
  std::string push;
  plc::ModbusPushConfig push_client;
};

struct CellConfig {
  ServerConfig server;
  SourceConfig source;
  DetectParams detect;  ///< the running defaults
  /// Named parameter sets: "stage.field=value" applied on top of `detect`.
  std::map<std::string, std::vector<std::string>> parameter_sets;
  OutputConfig output;
  PlcConfig plc;
  /// Every processed scan with its configuration, parameters and result (record/,
  /// docs/recording-format.md); `dir` "" = off. A failing disk stops recording, never detection.
  record::RecorderParams recording{.dir = ""};
  std::string log_level = "info";  ///< debug|info|warning|error
  /// Every field checked; the first error names the field ("server.workers = 0, must be
  /// >= 1", "parameter_sets.night: projection.footprint_px = 0, must be in [1, 31]").
  Status Validate() const;
  /// Detection parameters of a set ("" = the defaults): NOT_FOUND for an unknown set.
  Expected<DetectParams> ParamsFor(const std::string& parameter_set) const;
};

/// One configuration problem, for ValidateConfig: the field and a message naming it.
using FieldError = ParamError;

/// The tables of the cell fields outside `detect`, `catalogue` and `parameter_sets`, in file
/// order ("server.workers", ...). The sections' tables name rows without their section.
const ParamTable<ServerConfig>& ServerParamTable();
const ParamTable<SourceConfig>& SourceParamTable();
const ParamTable<OutputConfig>& OutputParamTable();
const ParamTable<PlcConfig>& PlcParamTable();
const ParamTable<record::RecorderParams>& RecordingParamTable();
const ParamTable<CellConfig>& CellParamTable();

/// docs/parameters.md: every detection, segmenter and cell parameter with type, unit, range,
/// default, source and description (`stevedored --parameters-markdown`).
std::string ParametersMarkdown();

/// Applies YAML text on top of `config` (absent keys keep their values). `origin` names the
/// text in messages ("cell.yaml"). Errors name the key and line: "cell.yaml:4: server.listn:
/// unknown field". Does not Validate().
Status ApplyYaml(const std::string& yaml, const std::string& origin, CellConfig& config);

/// ApplyYaml that goes on past an error: every valid key is applied to `config`, and every
/// error comes back with its field ("plc.frame"; "yaml" for a syntax error, after which nothing
/// is read) and a message with origin:line ("cell.yaml:4: plc.frame = 'x' is not one of ...").
/// `key_lines`, when given, receives the 1-based line of every key read ("server.workers"), so
/// that the checks' errors can point into the text too.
std::vector<FieldError> ApplyYamlAll(const std::string& yaml,
                                     const std::string& origin,
                                     CellConfig& config,
                                     std::map<std::string, int>* key_lines = nullptr);

/// Reads a file onto the defaults and validates.
Expected<CellConfig> LoadConfigFile(const std::string& path);

/// All errors of a configuration, each by field (Validate() stops at the first).
std::vector<FieldError> CheckConfig(const CellConfig& config);

/// The complete configuration as YAML; parsing it back gives the same config. Each key's
/// comment has its description, type, unit, range and default.
std::string ToYaml(const CellConfig& config, bool with_comments = true);

/// The frame the PLC's poses are in: plc.frame, with auto resolved by
/// detect.calibration.enabled.
plc::Frame PlcPoseFrame(const CellConfig& config);

/// The Modbus server's settings from plc.listen (HOST:PORT), plc.* and the resolved frame;
/// INVALID_ARGUMENT naming the field.
Expected<plc::ModbusServerConfig> PlcServerConfig(const CellConfig& config);

/// The push client's settings from plc.push (HOST:PORT) and plc.push_*, with the handshake
/// settings of the server and the resolved frame; INVALID_ARGUMENT naming the field.
Expected<plc::ModbusPushConfig> PushClientConfig(const CellConfig& config);

/// "HOST:PORT" split; INVALID_ARGUMENT naming `field` otherwise.
Status ParseHostPort(const std::string& text,
                     const std::string& field,
                     std::string& host,
                     int& port);
bool IsLoopbackHost(const std::string& host);

}  // namespace stevedore::service
