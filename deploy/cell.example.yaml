# Stevedore cell configuration (stevedored --config FILE). Every key is optional:
# an absent key keeps the default shown here. docs/configuration.md explains it.
server:
  # gRPC HOST:PORT; port 0 = any free port
  listen: "127.0.0.1:50051"
  # plaintext gRPC on a non-loopback address (otherwise TLS is required there)
  allow_insecure_remote: false
  # largest gRPC message either way [MiB], [1, 1024]; an inline 1.1 M-point scan is ~18 MB
  max_message_mb: 64
  # largest scan accepted, inline or uploaded [points], [1, 268435456]
  max_points: 4000000
  # an uploaded scan is kept this long [s]
  upload_ttl_s: 300
  # uploaded scans kept at once, [1, 256]
  max_uploads: 8
  # detections running at once, [1, 16]; each already uses every core
  workers: 1
  # detections waiting for a worker, [0, 256]; beyond: RESOURCE_EXHAUSTED
  queue_depth: 4
  # results kept for GetResult, [1, 10000]
  result_history: 32
  # results buffered per slow WatchResults subscriber before the oldest is dropped
  watch_buffer: 16
  # on SIGTERM, running calls get this long to finish before they are cancelled [s]
  shutdown_grace_s: 5
  tls:
    # server certificate chain (PEM file); empty = plaintext
    cert_pem: ""
    # private key of cert_pem (PEM file)
    key_pem: ""
    # CA bundle that client certificates must chain to (PEM file); empty = none
    client_ca_pem: ""
    # mutual TLS: refuse clients without a valid certificate
    require_client_cert: false
source:
  # where Trigger gets scans: simulator:SCENE | replay:DIR | lms4000:HOST:PORT
  spec: "simulator:default"
  # simulator: seed of the first scan, +1 per trigger
  seed: 1
  # acquisition deadline [s], [1, 600]
  timeout_s: 30
  lms4000:
    # lms4000: TCP connect timeout [ms]
    connect_timeout_ms: 2000
    # lms4000: wait for the answer to one CoLa-B command [ms]
    reply_timeout_ms: 2000
    # lms4000: no telegram for this long = the device stalled [ms] (600 Hz: 500 ms = 300 telegrams)
    receive_timeout_ms: 500
    # lms4000: first reconnect back-off [ms], doubling up to reconnect_max_ms
    reconnect_min_ms: 100
    # lms4000: longest reconnect back-off [ms]
    reconnect_max_ms: 5000
    # lms4000: log in (SetAccessMode 03) before configuring
    login: true
  sweep:
    # sweep axis: tilt (about sensor y) | linear (along sensor z)
    axis: "tilt"
    # encoder ticks per degree (tilt) or metre (linear); negative flips the direction
    ticks_per_unit: 10000
    # first axis position of a sweep [deg or m]
    start: -24
    # last axis position of a sweep [deg or m]
    end: 38
    # how near start/end a profile opens/closes a sweep, and the allowed backlash [deg or m]
    tolerance: 0.5
    # 0 = axis position from the encoder; else constant axis speed [deg/s or m/s], start to end
    speed: 0
    # profiles a complete sweep must have; 0 = any
    expected_profiles: 0
    # a longer sweep fails (bounds memory)
    max_profiles: 20000
    # shorter ranges are out of range [m] (LMS4000: 0.65)
    min_range_m: 0
    # longer ranges are out of range [m] (LMS4000: 3.15)
    max_range_m: 1000000000
output:
  # Euler angles of picks: zyx_kuka_abc (A, B, C) | xyz_fixed (roll, pitch, yaw)
  euler_convention: "zyx_kuka_abc"
plc:
  # Modbus TCP server HOST:PORT for the PLC; empty = off
  listen: ""
  # simultaneous PLC connections, 1..64; more are accepted and closed
  max_connections: 4
  # longest gap inside one Modbus request [ms]; then the connection is dropped
  byte_timeout_ms: 100
  # close a PLC connection silent this long [ms]; 0 = never
  idle_timeout_ms: 60000
  # how often the bridge asks whether the sensor is ok [ms]
  sensor_poll_ms: 500
  # 32-bit word order on the wire: abcd (high word first) | cdab
  word_order: "abcd"
  # orientation in the pose slots: zyx_kuka_abc | xyz_fixed | quaternion
  orientation: "zyx_kuka_abc"
  # frame of the poses: robot_base (needs detect.calibration) | sensor
  frame: "robot_base"
  # push mode: HOST:PORT of the PLC's Modbus server to write results into; empty = off
  push: ""
  # push mode: Modbus unit id of the PLC, 0..255
  push_unit_id: 1
  # push mode: PLC holding register where our 32-register command block starts
  push_command_address: 0
  # push mode: PLC holding register where our 120-register result block starts
  push_result_address: 100
  # push mode: read/write period [ms], 5..10000
  push_cycle_ms: 20
  # push mode: per request [ms]
  push_response_timeout_ms: 500
  # push mode: first back-off after a failure [ms], doubling up to push_reconnect_max_ms
  push_reconnect_initial_ms: 100
  # push mode: back-off cap [ms]
  push_reconnect_max_ms: 5000
  # objects per page, 1..4 (1 = one object per request, Pickit style)
  objects_per_page: 4
  # plc_heartbeat timeout [ms]: raises the watchdog flag, never stops the server; 0 = off
  watchdog_ms: 3000
  # vision_heartbeat increment period [ms], 10..1000
  heartbeat_period_ms: 500
recording:
  # record every processed scan here (one .stvrec file per cycle); empty = off
  dir: ""
  # cycles waiting for the disk (~20 MB each at 1 M points); then dropped
  max_queue: 4
  # retention: oldest recordings removed while the directory holds more [bytes]; 0 = no limit
  max_total_bytes: 21474836480
  # retention: recordings older than this are removed [s]; 0 = no limit
  max_age_s: 604800
  # after a failed write (disk full), cycles are dropped this long before the next try [s]
  retry_interval_s: 10
# Detection parameters (stage.field, as `stevedore detect --set`); docs/detection.md
detect:
  normals:
    # double; default 0.02
    radius_m: 0.02
    # int; default 8
    max_stencil_half: 8
    # int; default 5
    samples_per_axis: 5
    # int; default 5
    min_neighbours: 5
    # int; default 0
    threads: 0
  pile:
    # enum auto|three_points; default auto
    method: "auto"
    # int; default 200
    ransac_iterations: 200
    # double; default 0.04
    inlier_distance_m: 0.04
    # double; default 0.8
    min_facing: 0.8
    # int; default 4000
    max_samples: 4000
  projection:
    # double; default 0
    pixel_size_m: 0
    # double; default 0.75
    pixel_per_spacing: 0.75
    # int; default 5
    footprint_px: 5
    # bool; default false
    adaptive_footprint: false
    # double; default 0.3
    front_m: 0.3
    # double; default 1
    behind_m: 1
    # double; default 0.03
    occlusion_m: 0.03
    # double; default 0.02
    depth_edge_m: 0.02
    # double; default 0.005
    edge_curvature: 0.005
    # double; default 0.9
    edge_znormal: 0.9
    # int; default 5
    edge_window_px: 5
    # double; default 0.3
    edge_share: 0.3
    # double; default 0.02
    edge_min_length_m: 0.02
    # double; default 0
    equalise_spacing_m: 0
  watershed:
    # int; default 3
    gaussian_px: 3
    # double; default 0
    threshold: 0
    # double; default 0.9
    min_threshold: 0.9
    # int; default 1
    close_iterations: 1
    # int; default 1
    open_iterations: 1
    # double; default 0.02
    marker_distance_m: 0.02
  post:
    # enum evidence|thesis; default evidence
    method: "evidence"
    # double; default 0.85
    merge_line_foreground: 0.85
    # double; default 0.85
    merge_min_fill: 0.85
    # double; default 0.08
    min_side_m: 0.08
    # double; default 0.7
    min_fill: 0.7
    # double; default 0.3
    split_min_gap: 0.3
    # double; default 0.005
    split_band_m: 0.005
    # double; default 0.7
    split_any_gap_below_fill: 0.7
    # bool; default true
    groove_split: true
    # double; default 0.002
    groove_bin_m: 0.002
    # double; default 0.03
    groove_strip_m: 0.03
    # double; default 0.01
    groove_inner_m: 0.01
    # double; default 0.03
    groove_window_m: 0.03
    # double; default 0.003
    groove_centre_m: 0.003
    # double; default 8e-04
    groove_min_depth_m: 8e-04
    # double; default 0.8
    groove_min_share: 0.8
    # double; default 1
    small_sigma_k: 1
    # double; default 0.5
    merge_distance_fraction: 0.5
    # double; default 0.5
    keep_fraction: 0.5
    # double; default 0
    overlap_iou: 0
  geometry:
    # int; default 150
    min_points: 150
    # double; default 0.005
    max_plane_rmse_m: 0.005
    # double; default 0.08
    min_size_m: 0.08
    # double; default 1.5
    max_size_m: 1.5
    # double; default 45
    max_tilt_deg: 45
    # double; default 0.02
    grow_m: 0.02
    # double; default 0.002
    extent_bin_m: 0.002
    # double; default 0.2
    extent_min_share: 0.2
  refine:
    # bool; default true
    enabled: true
    # enum none|huber|cauchy; default cauchy
    loss: "cauchy"
    # double; default 0.002
    loss_scale_m: 0.002
    # int; default 400
    max_solve_points: 400
    # int; default 10
    max_iterations: 10
    # bool; default false
    graduated: false
    # double; default 0.006
    inlier_threshold_m: 0.006
    # double; default 0.006
    rect_behind_m: 0.006
    # double; default 0.005
    rect_front_m: 0.005
    # double; default 3
    rect_band_sigmas: 3
    # double; default 0.002
    rect_trim_fraction: 0.002
    # int; default 1000
    rect_fit_points: 1000
    # double; default 0.002
    extent_bin_m: 0.002
    # double; default 0.2
    extent_min_share: 0.2
    # int; default 200
    rect_orientation_points: 200
    # double; default 0.01
    coverage_cell_m: 0.01
    # double; default 0.55
    min_coverage: 0.55
    # double; default 0.5
    min_inlier_share: 0.5
    # double; default 15
    max_in_plane_deg: 15
    # double; default 30
    max_tilt_deg: 30
    # double; default 0.003
    confidence_rmse_m: 0.003
    # int; default 0
    threads: 0
  depth:
    # bool; default true
    enabled: true
    # double; default 1
    max_depth_m: 1
    # double; default 0.02
    band_m: 0.02
    # double; default 0.02
    span_margin_m: 0.02
    # double; default 20
    max_normal_deg: 20
    # double; default 0.005
    ray_tolerance_m: 0.005
    # int; default 150
    min_points: 150
    # double; default 10
    min_view_deg: 10
    # double; default 0.08
    min_depth_m: 0.08
    # double; default 0.03
    max_start_m: 0.03
    # double; default 0.015
    max_gap_m: 0.015
    # double; default 0.02
    extent_quantile: 0.02
    # int; default 10
    min_break_rays: 10
    # double; default 0.015
    far_band_m: 0.015
    # int; default 5
    min_open_rays: 5
    # double; default 0.6
    min_open_share: 0.6
    # int; default 400
    max_solve_points: 400
  picks:
    # enum top_down|highest_first|nearest_first|left_to_right; default top_down
    policy: "top_down"
    # bool; default true
    respect_support: true
    # double; default 0.04
    support_gap_m: 0.04
    # double; default 0.03
    min_support_overlap_m: 0.03
    # double; default 0.05
    row_band_m: 0.05
    # double; default 0.05
    column_band_m: 0.05
    # double; default 0.03
    depth_band_m: 0.03
    # bool; default false
    workspace_enabled: false
    # double; default -10
    workspace_min_x_m: -10
    # double; default -10
    workspace_min_y_m: -10
    # double; default -10
    workspace_min_z_m: -10
    # double; default 10
    workspace_max_x_m: 10
    # double; default 10
    workspace_max_y_m: 10
    # double; default 10
    workspace_max_z_m: 10
    # bool; default true
    gripper_check: true
    # double; default 0.2
    suction_width_m: 0.2
    # double; default 0.15
    suction_height_m: 0.15
    # double; default 0.02
    edge_margin_m: 0.02
    # double; default 0.3
    min_confidence: 0.3
  calibration:
    # bool; default false
    enabled: false
    # double; default 0
    x_m: 0
    # double; default 0
    y_m: 0
    # double; default 0
    z_m: 0
    # double; default 1
    qw: 1
    # double; default 0
    qx: 0
    # double; default 0
    qy: 0
    # double; default 0
    qz: 0
# Box catalogue: the carton types of this cell. Faces matching none are not offered as
# picks (merged pairs, half boxes, sacks); a match gives the box depth. Empty: the gates
# fall back to detect.geometry.min/max_size_m.
# - {name: "A", width_m: 0.40, height_m: 0.30, depth_m: 0.30, tolerance_m: 0.02}
catalogue: []
# Named parameter sets (select per request, or by PLC recipe number in name order):
# NAME: {stage: {field: value}}, applied on top of detect.
parameter_sets: {}
# debug | info | warning | error
log_level: "info"
