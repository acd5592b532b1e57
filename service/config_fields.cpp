// The cell configuration's parameter tables (core/param_table.hpp): every field outside
// `detect`, `catalogue` and `parameter_sets`, in file order, with unit, range and description.
// --print-default-config, the YAML reader, CheckConfig and docs/parameters.md read them.

#include <algorithm>

#include "service/config.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore::service {

namespace lms = sensors::lms4000;

const ParamTable<ServerConfig>& ServerParamTable() {
  using P = ServerConfig;
  using T = TlsConfig;
  static const ParamTable<T> tls = {
      TextRow("cert_pem", &T::cert_pem, "ours",
              "Server certificate chain (PEM file); empty = plaintext."),
      TextRow("key_pem", &T::key_pem, "ours", "Private key of cert_pem (PEM file)."),
      TextRow("client_ca_pem", &T::client_ca_pem, "ours",
              "CA bundle that client certificates must chain to (PEM file); empty = none."),
      BoolRow("require_client_cert", &T::require_client_cert, "ours",
              "Mutual TLS: refuse clients without a valid certificate."),
  };
  static const ParamTable<P> table = [] {
    ParamTable<P> t = {
        TextRow("listen", &P::listen, "ours", "gRPC HOST:PORT; port 0 = any free port."),
        BoolRow("allow_insecure_remote", &P::allow_insecure_remote, "ours",
                "Plaintext gRPC on a non-loopback address (otherwise TLS is required there)."),
        Row("max_message_mb", &P::max_message_mb, "MiB", Closed(1, 1024), "ours",
            "Largest gRPC message either way; an inline 1.1 M-point scan is ~18 MB."),
        Row("max_points", &P::max_points, "points", Closed(1, 268435456), "ours",
            "Largest scan accepted, inline or uploaded."),
        Row("upload_ttl_s", &P::upload_ttl_s, "s", Closed(1, 86400), "ours",
            "An uploaded scan is kept this long."),
        Row("max_uploads", &P::max_uploads, "", Closed(1, 256), "ours",
            "Uploaded scans kept at once, each up to max_points."),
        Row("max_upload_streams", &P::max_upload_streams, "", Closed(1, 256), "ours",
            "Uploads being received at once; beyond: RESOURCE_EXHAUSTED. Each holds what has "
            "arrived, at most max_points."),
        Row("max_upload_streams_per_peer", &P::max_upload_streams_per_peer, "", Closed(1, 256),
            "ours", "Uploads being received at once from one client host."),
        Row("upload_stall_s", &P::upload_stall_s, "s", Closed(1, 3600), "ours",
            "An upload that sends no chunk for this long is dropped (DEADLINE_EXCEEDED)."),
        Row("max_watch_streams", &P::max_watch_streams, "", Closed(1, 256), "ours",
            "WatchResults streams open at once; beyond: RESOURCE_EXHAUSTED. Each holds a server "
            "thread."),
        Row("max_watch_streams_per_peer", &P::max_watch_streams_per_peer, "", Closed(1, 256),
            "ours", "WatchResults streams open at once from one client host."),
        Row("workers", &P::workers, "", Closed(1, 16), "ours",
            "Detections running at once; each already uses every core."),
        Row("queue_depth", &P::queue_depth, "", Closed(0, 256), "ours",
            "Detections waiting for a worker; beyond: RESOURCE_EXHAUSTED."),
        Row("result_history", &P::result_history, "", Closed(1, 10000), "ours",
            "Results kept for GetResult."),
        Row("watch_buffer", &P::watch_buffer, "", Closed(1, 1000), "ours",
            "Results buffered per slow WatchResults subscriber before the oldest is dropped."),
        Row("shutdown_grace_s", &P::shutdown_grace_s, "s", Closed(0, 600), "ours",
            "On SIGTERM, running calls get this long to finish before they are cancelled."),
    };
    Append(t, Nest("tls.", &P::tls, tls));
    return t;
  }();
  return table;
}

const ParamTable<SourceConfig>& SourceParamTable() {
  using P = SourceConfig;
  using D = lms::Lms4000DriverParams;
  using S = lms::SweepParams;
  // host and port come from source.spec; scandatacfg is fixed (DIST1 + RSSI1 + encoder).
  static const ParamTable<D> driver = {
      Row("connect_timeout_ms", &D::connect_timeout_ms, "ms", Closed(1, 600000), "ours",
          "lms4000: TCP connect timeout."),
      Row("reply_timeout_ms", &D::reply_timeout_ms, "ms", Closed(1, 600000), "ours",
          "lms4000: wait for the answer to one CoLa-B command."),
      Row("receive_timeout_ms", &D::receive_timeout_ms, "ms", Closed(1, 600000),
          "LMS4000 datasheet",
          "lms4000: no telegram for this long = the device stalled (600 Hz: 500 ms = 300 "
          "telegrams)."),
      Row("reconnect_min_ms", &D::reconnect_min_ms, "ms", Closed(0, 600000), "ours",
          "lms4000: first reconnect back-off, doubling up to reconnect_max_ms."),
      Row("reconnect_max_ms", &D::reconnect_max_ms, "ms", Closed(0, 600000), "ours",
          "lms4000: longest reconnect back-off, at least reconnect_min_ms."),
      BoolRow("login", &D::login, "LMS4000 datasheet",
              "lms4000: log in (SetAccessMode 03) before configuring."),
  };
  static const ParamTable<S> sweep = {
      EnumRow<S, S::Axis>("axis", &S::axis,
                          {{"tilt", S::Axis::kTilt}, {"linear", S::Axis::kLinear}}, "ours",
                          "Sweep axis: tilt about sensor y, or linear along sensor z."),
      Row("ticks_per_unit", &S::ticks_per_unit, "ticks/deg or ticks/m", Finite(), "ours",
          "Encoder ticks per degree (tilt) or metre (linear), not 0; negative flips the "
          "direction."),
      Row("start", &S::start, "deg or m", Finite(), "ours", "First axis position of a sweep."),
      Row("end", &S::end, "deg or m", Finite(), "ours",
          "Last axis position of a sweep, not start."),
      Row("tolerance", &S::tolerance, "deg or m", Positive(), "ours",
          "How near start/end a profile opens/closes a sweep, and the allowed backlash; below "
          "|end - start| / 2."),
      Row("speed", &S::speed, "deg/s or m/s", Finite(), "ours",
          "0 = axis position from the encoder; else constant axis speed, start to end."),
      Row("expected_profiles", &S::expected_profiles, "", Closed(0, 36000), "ours",
          "Profiles a complete sweep must have; 0 = any; at most max_profiles."),
      Row("max_profiles", &S::max_profiles, "", Closed(1, 36000), "LMS4000 datasheet",
          "A longer sweep fails: bounds memory (36000 = a minute at 600 Hz, 841 beams each)."),
      Row("min_range_m", &S::min_range_m, "m", NonNegative(), "LMS4000 datasheet",
          "Shorter ranges are out of range (LMS4000: 0.65)."),
      Row("max_range_m", &S::max_range_m, "m", Positive(), "LMS4000 datasheet",
          "Longer ranges are out of range (LMS4000: 3.15); above min_range_m."),
  };
  static const ParamTable<P> table = [] {
    ParamTable<P> t = {
        TextRow("spec", &P::spec, "ours",
                "Where Trigger gets scans: simulator:SCENE | replay:DIR | lms4000:HOST:PORT."),
        Row("seed", &P::seed, "", AtLeast(0), "ours",
            "Simulator: seed of the first scan, +1 per trigger."),
        Row("timeout_s", &P::timeout_s, "s", Closed(1, 600), "ours", "Acquisition deadline."),
        Row("max_missing_fraction", &P::max_missing_fraction, "", Closed(0, 1), "ours",
            "A scan with a larger share of its profiles lost is degraded: no picks, PLC "
            "result scan_incomplete."),
        Row("max_gap_deg", &P::max_gap_deg, "deg", Closed(0, 90), "ours",
            "Tilt sweeps: a scan whose longest run of lost profiles spans more is degraded."),
        Row("max_gap_mm", &P::max_gap_mm, "mm", Closed(0, 10000), "ours",
            "Linear sweeps: a scan whose longest run of lost profiles spans more is degraded."),
    };
    Append(t, Nest("lms4000.", &P::driver, driver));
    Append(t, Nest("sweep.", &P::sweep, sweep));
    return t;
  }();
  return table;
}

const ParamTable<OutputConfig>& OutputParamTable() {
  using P = OutputConfig;
  static const ParamTable<P> table = {
      TextRow("euler_convention", &P::euler_convention, "ours",
              "Euler angles of picks: zyx_kuka_abc (A, B, C) | xyz_fixed (roll, pitch, yaw)."),
  };
  return table;
}

namespace {

/// plc.allowed_peers: IPv4 addresses or networks, comma-separated in text ("10.0.0.5,
/// 10.0.1.0/24"); their syntax is checked by ModbusServerConfig::Validate().
ParamRow<plc::ModbusServerConfig> PeerListRow() {
  using M = plc::ModbusServerConfig;
  ParamRow<M> r;
  r.name = r.member = "allowed_peers";
  r.type = ParamType::kString;
  r.source = "ours";
  r.description =
      "IPv4 addresses or networks allowed to connect, comma-separated (10.0.0.5,10.0.1.0/24); "
      "empty = any. Set it to the PLC's address in a cell.";
  r.get = [](const M& m) {
    std::string out;
    for (const std::string& peer : m.allowed_peers) out += (out.empty() ? "" : ",") + peer;
    return out;
  };
  r.set = [](M& m, const std::string& text) {
    m.allowed_peers.clear();
    size_t start = 0;
    while (start <= text.size() && !text.empty()) {
      const size_t comma = std::min(text.find(',', start), text.size());
      std::string peer = text.substr(start, comma - start);
      peer.erase(0, peer.find_first_not_of(' '));
      peer.erase(peer.find_last_not_of(' ') + 1);
      m.allowed_peers.push_back(peer);
      start = comma + 1;
    }
    return Status{};
  };
  return r;
}

}  // namespace

const ParamTable<PlcConfig>& PlcParamTable() {
  using P = PlcConfig;
  using M = plc::ModbusServerConfig;
  using H = plc::HandshakeConfig;
  using Q = plc::ModbusPushConfig;
  // listen_host/listen_port come from plc.listen; the push client's host/port from plc.push,
  // its handshake and sensor_poll_ms from the server's.
  static const ParamTable<M> server = {
      Row("max_connections", &M::max_connections, "", Closed(1, 64), "ours",
          "Simultaneous PLC connections; more are accepted and closed."),
      Row("byte_timeout_ms", &M::byte_timeout_ms, "ms", Closed(1, 10000), "ours",
          "Longest gap inside one Modbus request; then the connection is dropped."),
      Row("frame_timeout_ms", &M::frame_timeout_ms, "ms", Closed(1, 60000), "ours",
          "A request must be complete this long after its first byte; then the connection is "
          "dropped (a frame is at most 260 bytes)."),
      Row("evict_idle_ms", &M::evict_idle_ms, "ms", Closed(0, 3600000), "ours",
          "At max_connections a newcomer takes the slot of the connection idle the longest if "
          "it has sent nothing this long; a polling PLC is never idle that long."),
      PeerListRow(),
      Row("idle_timeout_ms", &M::idle_timeout_ms, "ms", Closed(0, 86400000), "ours",
          "Close a PLC connection silent this long; 0 = never, else >= 100."),
      Row("sensor_poll_ms", &M::sensor_poll_ms, "ms", Closed(10, 60000), "ours",
          "How often the bridge asks whether the sensor is ok."),
  };
  static const ParamTable<H> handshake = {
      EnumRow<H, plc::WordOrder>("word_order", &H::word_order,
                                 {{"abcd", plc::WordOrder::kAbcd}, {"cdab", plc::WordOrder::kCdab}},
                                 "ours", "32-bit word order on the wire: abcd = high word first."),
      EnumRow<H, EulerConvention>("orientation", &H::orientation,
                                  {{"zyx_kuka_abc", EulerConvention::kZyxKukaAbc},
                                   {"xyz_fixed", EulerConvention::kXyzFixed},
                                   {"quaternion", EulerConvention::kQuaternion}},
                                  "ours", "Orientation in the pose slots."),
      Row("objects_per_page", &H::objects_per_page, "", Closed(1, 4), "ours",
          "Objects per page (1 = one object per request, Pickit style)."),
      Row("watchdog_ms", &H::watchdog_ms, "ms", Closed(0, 600000), "ours",
          "plc_heartbeat timeout: raises the watchdog flag, never stops the server; 0 = off, "
          "else >= 100."),
      Row("heartbeat_period_ms", &H::heartbeat_period_ms, "ms", Closed(10, 1000), "ours",
          "vision_heartbeat increment period (>= 1 Hz)."),
  };
  static const ParamTable<Q> push = {
      Row("unit_id", &Q::unit_id, "", Closed(0, 255), "ours",
          "Push mode: Modbus unit id of the PLC."),
      Row("command_address", &Q::command_address, "", Closed(0, 65536 - 32), "ours",
          "Push mode: PLC holding register where our 32-register command block starts."),
      Row("result_address", &Q::result_address, "", Closed(0, 65536 - 120), "ours",
          "Push mode: PLC holding register where our 120-register result block starts."),
      Row("cycle_ms", &Q::cycle_ms, "ms", Closed(5, 10000), "ours",
          "Push mode: read/write period."),
      Row("response_timeout_ms", &Q::response_timeout_ms, "ms", Closed(10, 10000), "ours",
          "Push mode: timeout per request."),
      Row("reconnect_initial_ms", &Q::reconnect_initial_ms, "ms", Closed(10, 60000), "ours",
          "Push mode: first back-off after a failure, doubling up to push_reconnect_max_ms."),
      Row("reconnect_max_ms", &Q::reconnect_max_ms, "ms", Closed(10, 600000), "ours",
          "Push mode: back-off cap, at least push_reconnect_initial_ms."),
  };
  static const ParamTable<P> table = [] {
    ParamTable<P> t = {
        TextRow("listen", &P::listen, "ours",
                "Modbus TCP server HOST:PORT for the PLC; empty = off."),
    };
    Append(t, Nest("", &P::server, server));
    ParamTable<M> handshake_of_server;
    for (const auto& h : handshake)
      handshake_of_server.push_back(Lift(h.name, "handshake", &M::handshake, h));
    const ParamTable<P> hs = Nest("", &P::server, handshake_of_server);
    const ParamRow<P> push_host = TextRow(
        "push", &P::push, "ours",
        "Push mode: HOST:PORT of the PLC's Modbus server to write results into; empty = off.");
    // The bridge serves sensor or robot-base poses; the container frame has no source here.
    const ParamRow<P> frame = EnumRow<P, PlcFrame>(
        "frame", &P::frame,
        {{"auto", PlcFrame::kAuto},
         {"robot_base", PlcFrame::kRobotBase},
         {"sensor", PlcFrame::kSensor}},
        "ours",
        "Frame of the poses; auto = robot_base when detect.calibration.enabled, else sensor; "
        "robot_base without a calibration is refused at start.");
    // File order: listen, server, handshake enums, frame, push, push_*, page, watchdog,
    // heartbeat.
    Append(t, ParamTable<P>(hs.begin(), hs.begin() + 2));
    t.push_back(frame);
    t.push_back(push_host);
    for (const auto& q : push)
      t.push_back(Lift("push_" + q.name, "push_client", &P::push_client, q));
    Append(t, ParamTable<P>(hs.begin() + 2, hs.end()));
    for (auto& r : t)
      if (r.member.empty() || r.member == "handshake") r.member = "server";
    return t;
  }();
  return table;
}

const ParamTable<record::RecorderParams>& RecordingParamTable() {
  using P = record::RecorderParams;
  static const ParamTable<P> table = {
      TextRow("dir", &P::dir, "ours",
              "Record every processed scan here (one .stvrec file per cycle); empty = off."),
      Row("max_queue", &P::max_queue, "cycles", Closed(1, 64), "ours",
          "Cycles waiting for the disk (~20 MB each at 1 M points); then dropped."),
      Row("max_total_bytes", &P::max_total_bytes, "bytes", AtLeast(0), "ours",
          "Retention: oldest recordings removed while the directory holds more; 0 = no "
          "limit."),
      Row("max_age_s", &P::max_age_s, "s", NonNegative(), "ours",
          "Retention: recordings older than this are removed; 0 = no limit."),
      Row("retry_interval_s", &P::retry_interval_s, "s", Closed(0, 86400), "ours",
          "After a failed write (disk full), cycles are dropped this long before the next try."),
  };
  return table;
}

const ParamTable<CellConfig>& CellParamTable() {
  using P = CellConfig;
  static const ParamTable<P> table = [] {
    ParamTable<P> t;
    Append(t, Nest("server.", &P::server, ServerParamTable()));
    Append(t, Nest("source.", &P::source, SourceParamTable()));
    Append(t, Nest("output.", &P::output, OutputParamTable()));
    Append(t, Nest("plc.", &P::plc, PlcParamTable()));
    Append(t, Nest("recording.", &P::recording, RecordingParamTable()));
    t.push_back(TextRow("log_level", &P::log_level, "ours", "debug | info | warning | error."));
    return t;
  }();
  return table;
}

}  // namespace stevedore::service
