# Stevedore cell configuration (stevedored --config FILE). Every key is optional:
# an absent key keeps the default shown here. docs/configuration.md explains the
# file, docs/parameters.md every key.
server:
  # gRPC HOST:PORT; port 0 = any free port. (string; default "127.0.0.1:50051")
  listen: "127.0.0.1:50051"
  # Plaintext gRPC on a non-loopback address (otherwise TLS is required there). (bool; default
  # false)
  allow_insecure_remote: false
  # Largest gRPC message either way; an inline 1.1 M-point scan is ~18 MB. (int [MiB], in [1, 1024];
  # default 64)
  max_message_mb: 64
  # Largest scan accepted, inline or uploaded. (int [points], in [1, 268435456]; default 4000000)
  max_points: 4000000
  # An uploaded scan is kept this long. (int [s], in [1, 86400]; default 300)
  upload_ttl_s: 300
  # Uploaded scans kept at once, each up to max_points. (int, in [1, 256]; default 8)
  max_uploads: 8
  # Uploads being received at once; beyond: RESOURCE_EXHAUSTED. Each holds what has arrived, at most
  # max_points. (int, in [1, 256]; default 8)
  max_upload_streams: 8
  # Uploads being received at once from one client host. (int, in [1, 256]; default 4)
  max_upload_streams_per_peer: 4
  # An upload that sends no chunk for this long is dropped (DEADLINE_EXCEEDED). (int [s], in [1,
  # 3600]; default 10)
  upload_stall_s: 10
  # WatchResults streams open at once; beyond: RESOURCE_EXHAUSTED. Each holds a server thread. (int,
  # in [1, 256]; default 32)
  max_watch_streams: 32
  # WatchResults streams open at once from one client host. (int, in [1, 256]; default 8)
  max_watch_streams_per_peer: 8
  # Detections running at once; each already uses every core. (int, in [1, 16]; default 1)
  workers: 1
  # Detections waiting for a worker; beyond: RESOURCE_EXHAUSTED. (int, in [0, 256]; default 4)
  queue_depth: 4
  # Results kept for GetResult. (int, in [1, 10000]; default 32)
  result_history: 32
  # Results buffered per slow WatchResults subscriber before the oldest is dropped. (int, in [1,
  # 1000]; default 16)
  watch_buffer: 16
  # On SIGTERM, running calls get this long to finish before they are cancelled. (int [s], in [0,
  # 600]; default 5)
  shutdown_grace_s: 5
  tls:
    # Server certificate chain (PEM file); empty = plaintext. (string; default "")
    cert_pem: ""
    # Private key of cert_pem (PEM file). (string; default "")
    key_pem: ""
    # CA bundle that client certificates must chain to (PEM file); empty = none. (string; default
    # "")
    client_ca_pem: ""
    # Mutual TLS: refuse clients without a valid certificate. (bool; default false)
    require_client_cert: false
source:
  # Where Trigger gets scans: simulator:SCENE | replay:DIR | lms4000:HOST:PORT. (string; default
  # "simulator:default")
  spec: "simulator:default"
  # Simulator: seed of the first scan, +1 per trigger. (uint64, in [0, inf); default 1)
  seed: 1
  # Acquisition deadline. (int [s], in [1, 600]; default 30)
  timeout_s: 30
  # A scan with a larger share of its profiles lost is degraded: no picks, PLC result
  # scan_incomplete. (double, in [0, 1]; default 0.01)
  max_missing_fraction: 0.01
  # Tilt sweeps: a scan whose longest run of lost profiles spans more is degraded. (double [deg], in
  # [0, 90]; default 0.5)
  max_gap_deg: 0.5
  # Linear sweeps: a scan whose longest run of lost profiles spans more is degraded. (double [mm],
  # in [0, 10000]; default 22)
  max_gap_mm: 22
  lms4000:
    # lms4000: TCP connect timeout. (int [ms], in [1, 600000]; default 2000)
    connect_timeout_ms: 2000
    # lms4000: wait for the answer to one CoLa-B command. (int [ms], in [1, 600000]; default 2000)
    reply_timeout_ms: 2000
    # lms4000: no telegram for this long = the device stalled (600 Hz: 500 ms = 300 telegrams). (int
    # [ms], in [1, 600000]; default 500)
    receive_timeout_ms: 500
    # lms4000: first reconnect back-off, doubling up to reconnect_max_ms. (int [ms], in [0, 600000];
    # default 100)
    reconnect_min_ms: 100
    # lms4000: longest reconnect back-off, at least reconnect_min_ms. (int [ms], in [0, 600000];
    # default 5000)
    reconnect_max_ms: 5000
    # lms4000: log in (SetAccessMode 03) before configuring. (bool; default true)
    login: true
  sweep:
    # Sweep axis: tilt about sensor y, or linear along sensor z. (enum: tilt|linear; default tilt)
    axis: "tilt"
    # Encoder ticks per degree (tilt) or metre (linear), not 0; negative flips the direction.
    # (double [ticks/deg or ticks/m], in (-inf, inf); default 10000)
    ticks_per_unit: 10000
    # First axis position of a sweep. (double [deg or m], in (-inf, inf); default -24)
    start: -24
    # Last axis position of a sweep, not start. (double [deg or m], in (-inf, inf); default 38)
    end: 38
    # How near start/end a profile opens/closes a sweep, and the allowed backlash; below |end -
    # start| / 2. (double [deg or m], in (0, inf); default 0.5)
    tolerance: 0.5
    # 0 = axis position from the encoder; else constant axis speed, start to end. (double [deg/s or
    # m/s], in (-inf, inf); default 0)
    speed: 0
    # Profiles a complete sweep must have; 0 = any; at most max_profiles. (int, in [0, 36000];
    # default 0)
    expected_profiles: 0
    # A longer sweep fails: bounds memory (36000 = a minute at 600 Hz, 841 beams each). (int, in [1,
    # 36000]; default 20000)
    max_profiles: 20000
    # Shorter ranges are out of range (LMS4000: 0.65). (double [m], in [0, inf); default 0)
    min_range_m: 0
    # Longer ranges are out of range (LMS4000: 3.15); above min_range_m. (double [m], in (0, inf);
    # default 1e+09)
    max_range_m: 1e+09
output:
  # Euler angles of picks: zyx_kuka_abc (A, B, C) | xyz_fixed (roll, pitch, yaw). (string; default
  # "zyx_kuka_abc")
  euler_convention: "zyx_kuka_abc"
plc:
  # Modbus TCP server HOST:PORT for the PLC; empty = off. (string; default "")
  listen: ""
  # Simultaneous PLC connections; more are accepted and closed. (int, in [1, 64]; default 4)
  max_connections: 4
  # Longest gap inside one Modbus request; then the connection is dropped. (int [ms], in [1, 10000];
  # default 100)
  byte_timeout_ms: 100
  # A request must be complete this long after its first byte; then the connection is dropped (a
  # frame is at most 260 bytes). (int [ms], in [1, 60000]; default 1000)
  frame_timeout_ms: 1000
  # At max_connections a newcomer takes the slot of the connection idle the longest if it has sent
  # nothing this long; a polling PLC is never idle that long. (int [ms], in [0, 3.6e+06]; default
  # 2000)
  evict_idle_ms: 2000
  # IPv4 addresses or networks allowed to connect, comma-separated (10.0.0.5,10.0.1.0/24); empty =
  # any. Set it to the PLC's address in a cell. (string; default "")
  allowed_peers: ""
  # Close a PLC connection silent this long; 0 = never, else >= 100. (int [ms], in [0, 8.64e+07];
  # default 60000)
  idle_timeout_ms: 60000
  # How often the bridge asks whether the sensor is ok. (int [ms], in [10, 60000]; default 500)
  sensor_poll_ms: 500
  # 32-bit word order on the wire: abcd = high word first. (enum: abcd|cdab; default abcd)
  word_order: "abcd"
  # Orientation in the pose slots. (enum: zyx_kuka_abc|xyz_fixed|quaternion; default zyx_kuka_abc)
  orientation: "zyx_kuka_abc"
  # Frame of the poses; auto = robot_base when detect.calibration.enabled, else sensor; robot_base
  # without a calibration is refused at start. (enum: auto|robot_base|sensor; default auto)
  frame: "auto"
  # Push mode: HOST:PORT of the PLC's Modbus server to write results into; empty = off. (string;
  # default "")
  push: ""
  # Push mode: Modbus unit id of the PLC. (int, in [0, 255]; default 1)
  push_unit_id: 1
  # Push mode: PLC holding register where our 32-register command block starts. (int, in [0, 65504];
  # default 0)
  push_command_address: 0
  # Push mode: PLC holding register where our 120-register result block starts. (int, in [0, 65416];
  # default 100)
  push_result_address: 100
  # Push mode: read/write period. (int [ms], in [5, 10000]; default 20)
  push_cycle_ms: 20
  # Push mode: timeout per request. (int [ms], in [10, 10000]; default 500)
  push_response_timeout_ms: 500
  # Push mode: first back-off after a failure, doubling up to push_reconnect_max_ms. (int [ms], in
  # [10, 60000]; default 100)
  push_reconnect_initial_ms: 100
  # Push mode: back-off cap, at least push_reconnect_initial_ms. (int [ms], in [10, 600000]; default
  # 5000)
  push_reconnect_max_ms: 5000
  # Objects per page (1 = one object per request, Pickit style). (int, in [1, 4]; default 4)
  objects_per_page: 4
  # plc_heartbeat timeout: raises the watchdog flag, never stops the server; 0 = off, else >= 100.
  # (int [ms], in [0, 600000]; default 3000)
  watchdog_ms: 3000
  # vision_heartbeat increment period (>= 1 Hz). (int [ms], in [10, 1000]; default 500)
  heartbeat_period_ms: 500
recording:
  # Record every processed scan here (one .stvrec file per cycle); empty = off. (string; default "")
  dir: ""
  # Cycles waiting for the disk (~20 MB each at 1 M points); then dropped. (uint64 [cycles], in [1,
  # 64]; default 4)
  max_queue: 4
  # Retention: oldest recordings removed while the directory holds more; 0 = no limit. (uint64
  # [bytes], in [0, inf); default 21474836480)
  max_total_bytes: 21474836480
  # Retention: recordings older than this are removed; 0 = no limit. (double [s], in [0, inf);
  # default 604800)
  max_age_s: 604800
  # After a failed write (disk full), cycles are dropped this long before the next try. (double [s],
  # in [0, 86400]; default 10)
  retry_interval_s: 10
# Detection parameters (stage.field, as `stevedore detect --set`); docs/detection.md
detect:
  regrid:
    # Put an unorganised sweep back on its profile x beam grid from each point's beam and sweep
    # angle, so that it takes the organised path. (bool; default true)
    enabled: true
    # Angular step between the beams of a profile. (double [deg], in [0.001, 10]; default 0.0833)
    beam_step_deg: 0.0833
    # A point's scan angle within this of a beam puts it on the lattice. (double [steps], in [0.001,
    # 0.5]; default 0.15)
    max_beam_offset: 0.15
    # Fewer of the valid points on the beam lattice: the cloud is used as it is. (double, in [0, 1];
    # default 0.99)
    min_on_lattice: 0.99
    # Points whose sweep angle (tilt) or position (linear) differ by less are one profile; float
    # rounding is ~1e-7, the sweep step ~1e-3. (double [rad or m], in [1e-09, 0.01]; default 1e-05)
    profile_tolerance: 1e-05
    # A larger share of points finding their cell taken: not one sweep, used as it is. (double, in
    # [0, 1]; default 0.01)
    max_collisions: 0.01
    # A wider lattice is not one line lidar's fan: used as it is. (int, in [1, 65536]; default 4096)
    max_beams: 4096
    # More profiles are not one sweep: used as it is. (int, in [1, 100000]; default 20000)
    max_profiles: 20000
  front_returns:
    # Take out the returns of stretch film and dust: peaks towards the sensor in every grid
    # direction. (bool; default true)
    enabled: true
    # A return this much farther than a point lies behind it (3 x the range noise). (double [m], in
    # [0.0005, 0.1]; default 0.0035)
    min_step_m: 0.0035
    # A return farther behind than this is a gap or the wall, not the surface under the film.
    # (double [m], in [0.001, 0.5]; default 0.03)
    max_behind_m: 0.03
    # Cells looked at on each side of a point for a return behind it. (int [cells], in [1, 16];
    # default 6)
    reach_cells: 6
  range_walk:
    # Estimate the range bias of the echo amplitude from the scan and take it out (labels, print and
    # tape read nearer or farther than the board). (bool; default true)
    enabled: true
    # Knots of the bias curve, at quantiles of the log amplitude (RSSI x range^2). (int, in [2, 32];
    # default 8)
    knots: 8
    # A larger range step at an amplitude edge is not one surface. (double [m], in [0.001, 0.05];
    # default 0.008)
    max_pair_step_m: 0.008
    # A smaller amplitude change between two runs is no edge. (double, in [1.05, 100]; default 1.4)
    min_amplitude_ratio: 1.4
    # Cells of the flat run either side of an amplitude edge. (int [cells], in [2, 16]; default 4)
    plateau_cells: 4
    # Amplitude spread (max / min) allowed within a run. (double, in [1, 100]; default 1.25)
    max_side_ratio: 1.25
    # Range RMS about a run's line: the sensor noise, not a rounded edge. (double [m], in [0.0001,
    # 0.02]; default 0.0015)
    max_plateau_rms_m: 0.0015
    # The two runs' slopes per cell agree within this. (double [m], in [0, 0.02]; default 5e-04)
    max_slope_change_m: 5e-04
    # Fewer informative neighbour pairs: the scan is used as it is. (int, in [10, 1e+07]; default
    # 300)
    min_pairs: 300
    # The bias at a knot is clamped to +- this. (double [m], in [0, 0.05]; default 0.015)
    max_bias_m: 0.015
    # A curve whose largest bias is below this is not applied (within the noise). (double [m], in
    # [0, 0.05]; default 0.001)
    min_bias_m: 0.001
  normals:
    # Neighbourhood radius of the plane fit. (double [m], in (0, 0.5]; default 0.02)
    radius_m: 0.02
    # Organised scans: largest stencil half-width (256 cells: ~0.8 m at 3 mm spacing). (int [cells],
    # in [1, 256]; default 8)
    max_stencil_half: 8
    # Organised scans: stencil samples along each grid axis, odd. (int, in [3, 15]; default 5)
    samples_per_axis: 5
    # Fewer accepted neighbours (the point included) give a NaN normal. (int, in [3, 10000]; default
    # 5)
    min_neighbours: 5
    # Worker threads; 0 = all cores; the result does not depend on it. (int, in [0, 256]; default 0)
    threads: 0
  pile:
    # How the pile frame is found: RANSAC on the scan, or the thesis's three user points. (enum:
    # auto|three_points; default auto)
    method: "auto"
    # RANSAC trials for the face plane, each over at most max_samples points. (int, in [1, 10000];
    # default 200)
    ransac_iterations: 200
    # Face points lie within this of the plane; the wall is not flat (depth offsets, bulges).
    # (double [m], in (0, 0.5]; default 0.04)
    inlier_distance_m: 0.04
    # Candidate points: cos(normal, direction to the sensor) at least this. (double, in [0, 1);
    # default 0.8)
    min_facing: 0.8
    # Points drawn for RANSAC and the axis histogram. (int, in [100, 100000]; default 4000)
    max_samples: 4000
    # A normal with |n . face| below this votes for the pile axes. (double, in (0, 1); default 0.25)
    perpendicular_max_cos: 0.25
    # Fewer votes: up is the sensor z projected on the face. (int, in [0, 100000]; default 300)
    min_axis_votes: 300
    # RANSAC seed; results are deterministic per seed. (uint64, in [0, inf); default 1)
    seed: 1
  projection:
    # Image pixel edge; 0 = pixel_per_spacing x the measured point spacing, clamped to [1.5, 10] mm.
    # (double [m], in [0, 0.05]; default 0)
    pixel_size_m: 0
    # Pixel edge in point spacings when pixel_size_m is 0. (double, in (0, 4]; default 0.75)
    pixel_per_spacing: 0.75
    # Laser footprint, square side k (odd). (int [px], in [1, 31]; default 5)
    footprint_px: 5
    # Footprint from the local point spacing instead of k (deformable projection). (bool; default
    # false)
    adaptive_footprint: false
    # Project points up to this far in front of the pile face. (double [m], in [0, 3.15]; default
    # 0.3)
    front_m: 0.3
    # Project points up to this far behind the pile face. (double [m], in [0, 3.15]; default 1)
    behind_m: 1
    # A point this far behind the front-most surface of its pixel does not paint it; >= 3.15 = off.
    # (double [m], in (0, 10]; default 0.03)
    occlusion_m: 0.03
    # Front-depth step between neighbouring pixels that makes a boundary; >= 3.15 = off. (double
    # [m], in (0, 10]; default 0.02)
    depth_edge_m: 0.02
    # Edge points: surface variation above this; 1 = off (z-normal only, as the thesis). (double, in
    # (0, 1]; default 0.005)
    edge_curvature: 0.005
    # Edge points also: z-normal below this. (double, in [0, 1]; default 0.9)
    edge_znormal: 0.9
    # Edge vote window side (odd). (int [px], in [1, 31]; default 5)
    edge_window_px: 5
    # A pixel is an edge when at least this share (and 2) of the front points in its window are edge
    # points; 1 = off. (double, in (0, 1]; default 0.3)
    edge_share: 0.3
    # Keep only edge pixels on horizontal or vertical runs at least this long; 0 = all. (double [m],
    # in [0, 1.5]; default 0.02)
    edge_min_length_m: 0.02
    # Density equalisation: where points are denser than this spacing only a share paints the image;
    # 0 = off. (double [m], in [0, 0.05]; default 0)
    equalise_spacing_m: 0
    # Larger images are refused (8000^2 float pixels are 256 MB per image). (int [px], in [16,
    # 8000]; default 6000)
    max_image_side: 6000
  watershed:
    # Gaussian window side (odd); 1 = no smoothing. (int [px], in [1, 31]; default 3)
    gaussian_px: 3
    # Foreground: z-normal above this; 0 = Otsu. (double, in [0, 1); default 0)
    threshold: 0
    # Otsu's threshold is never taken below this. (double, in [0, 1); default 0.9)
    min_threshold: 0.9
    # 3 x 3 dilations, then as many erosions: fills holes. (int, in [0, 20]; default 1)
    close_iterations: 1
    # 3 x 3 erosions, then as many dilations: cuts thin bridges. (int, in [0, 20]; default 1)
    open_iterations: 1
    # Markers: connected pixels farther than this from the background; at most half the largest
    # carton. (double [m], in (0, 0.75]; default 0.02)
    marker_distance_m: 0.02
  post:
    # Region post-processing: ours (evidence of cut lines) or the thesis's statistical merge. (enum:
    # evidence|thesis; default evidence)
    method: "evidence"
    # Evidence: merge two regions if this share of their cut line is foreground. (double, in [0, 1];
    # default 0.85)
    merge_line_foreground: 0.85
    # Evidence: and the union fills its rotated rectangle this well. (double, in [0, 1]; default
    # 0.85)
    merge_min_fill: 0.85
    # Evidence: regions narrower than this are dropped (at most the sensor's 3 m range). (double
    # [m], in [0, 3]; default 0.08)
    min_side_m: 0.08
    # Evidence: regions filling less of their rectangle are dropped. (double, in [0, 1]; default
    # 0.7)
    min_fill: 0.7
    # Evidence: split a region along a straight cut when this share of the cut is not the region; 1
    # = never. (double, in [0, 1]; default 0.3)
    split_min_gap: 0.3
    # Evidence: a cut position counts as region only if region pixels span +- this across it (at
    # most 10 cm, half the smallest carton: wider bands cut nothing). (double [m], in [0, 0.1];
    # default 0.005)
    split_band_m: 0.005
    # Evidence: regions filling less than this count every gap on a cut, not only slits. (double, in
    # [0, 1]; default 0.7)
    split_any_gap_below_fill: 0.7
    # Thesis: a region is too small when its area is below mean - k sigma. (double, in [0, inf);
    # default 1)
    small_sigma_k: 1
    # Thesis: merge if the centre distance is below this x the mean. (double, in [0, inf); default
    # 0.5)
    merge_distance_fraction: 0.5
    # Thesis: keep unmerged small regions above this x the ideal area. (double, in [0, inf); default
    # 0.5)
    keep_fraction: 0.5
    # Thesis: prune rectangle pairs whose IoU exceeds this. (double, in [0, 1]; default 0)
    overlap_iou: 0
  groove:
    # Cut faces along a V-shaped groove (merged pairs); only with post.method evidence. (bool;
    # default true)
    enabled: true
    # Profile bin across the cut, about the point spacing (3 mm at 2 m). (double [m], in [0.0005,
    # 0.05]; default 0.002)
    bin_m: 0.002
    # The face is cut into strips this long along the cut; each strip votes. (double [m], in [0.005,
    # 1.5]; default 0.03)
    strip_m: 0.03
    # Flanks of the V run from inner_m to window_m either side; window >= inner >= bin. (double [m],
    # in [0, 0.2]; default 0.01)
    inner_m: 0.01
    # Outer end of the V's flanks. (double [m], in [0, 0.2]; default 0.03)
    window_m: 0.03
    # The V's centre height is the mean within +- this; below inner_m. (double [m], in [0, 0.2];
    # default 0.003)
    centre_m: 0.003
    # A strip votes when its V is at least this deep (merged pairs 0.9-1.6 mm). (double [m], in (0,
    # 0.05]; default 8e-04)
    min_depth_m: 8e-04
    # Cut when at least this share of the strips vote. (double, in [0, 1]; default 0.8)
    min_share: 0.8
  face_merge:
    # Put back together the two halves of a face split along its flap seam. (bool; default true)
    enabled: true
    # The halves are at most this far apart across the seam. (double [m], in [0, 0.1]; default 0.05)
    max_separation_m: 0.05
    # Their ends along the seam agree within this (one carton's sides). (double [m], in [0, 0.05];
    # default 0.008)
    side_tolerance_m: 0.008
    # The seam lies within this share of the face's height from its middle. (double, in [0, 0.5];
    # default 0.15)
    max_seam_offset: 0.15
    # The halves' planes at the seam differ by at most this (a flap's lift). (double [m], in [0,
    # 0.05]; default 0.005)
    max_step_m: 0.005
    # Their slopes along the seam differ by at most this (one rigid face). (double [deg], in [0,
    # 10]; default 0.2)
    max_slope_deg: 0.2
    # Each half's plane is fitted on this band beside the seam. (double [m], in [0.005, 0.5];
    # default 0.06)
    band_m: 0.06
    # Leaving out this much next to the seam (its flanks). (double [m], in [0, 0.1]; default 0.012)
    skip_m: 0.012
  geometry:
    # Regions with fewer labelled points are rejected. (int, in [3, inf); default 150)
    min_points: 150
    # A flatter face is a carton; sacks bulge far more. (double [m], in (0, inf); default 0.005)
    max_plane_rmse_m: 0.005
    # A smaller face side is rejected. (double [m], in [0, inf); default 0.08)
    min_size_m: 0.08
    # A larger face side is rejected; above min_size_m. (double [m], in (0, inf); default 1.5)
    max_size_m: 1.5
    # Face normal against the pile normal; larger is a side or top face. (double [deg], in (0, 90];
    # default 45)
    max_tilt_deg: 45
    # Regions grow this far into the edge band around them, so a face includes its rounded edges.
    # (double [m], in [0, 0.1]; default 0.02)
    grow_m: 0.02
    # Extents: histogram bin along each face axis. (double [m], in [0.0005, 0.1]; default 0.002)
    extent_bin_m: 0.002
    # An extent ends where bins fall below this x the median bin. (double, in [0, 1); default 0.2)
    extent_min_share: 0.2
  refine:
    # false: boxes keep their first geometry (PCA plane, histogram extents). (bool; default true)
    enabled: true
    # Robust loss on the signed point-plane distance; Cauchy gives gross outliers (veil points)
    # almost no weight. (enum: none|huber|cauchy; default cauchy)
    loss: "cauchy"
    # Final loss scale, ~2.5 x the LMS4000 range noise (0.8 mm 1-sigma). (double [m], in (0, 1];
    # default 0.002)
    loss_scale_m: 0.002
    # The plane solve uses at most this many face points, evenly strided (a full face has ~20k).
    # (int, in [50, 20000]; default 400)
    max_solve_points: 400
    # Ceres iterations per solve (at most 6 solves run). (int, in [1, 1000]; default 10)
    max_iterations: 10
    # Start with a wide loss scale and shrink it; false = one solve at loss_scale_m. (bool; default
    # false)
    graduated: false
    # A point within this of the plane is an inlier for rmse_m and num_inliers (reporting only).
    # (double [m], in (0, 1]; default 0.006)
    inlier_threshold_m: 0.006
    # Rectangle fit: points up to this far behind the plane count. (double [m], in [0, 1]; default
    # 0.006)
    rect_behind_m: 0.006
    # Rectangle fit: points up to this far in front of the plane count. (double [m], in [0, 1];
    # default 0.005)
    rect_front_m: 0.005
    # Or, if larger, this many robust sigmas of the distances on both sides. (double, in [0, 100];
    # default 3)
    rect_band_sigmas: 3
    # Orientation fit: share of points allowed beyond each rectangle side. (double, in [0, 0.2);
    # default 0.002)
    rect_trim_fraction: 0.002
    # The rectangle's orientation comes from at most this many band points. (int, in [100, 100000];
    # default 1000)
    rect_fit_points: 1000
    # Extents along the fitted axes: histogram bin; 0.5 mm is 1/5 of the point spacing. (double [m],
    # in [0.0005, 0.1]; default 0.002)
    extent_bin_m: 0.002
    # An extent ends where bins fall below this x the median non-empty bin. (double, in [0, 1);
    # default 0.2)
    extent_min_share: 0.2
    # The rectangle's angle search runs on at most this many points. (int, in [100, 20000]; default
    # 200)
    rect_orientation_points: 200
    # Coverage grid cell; must exceed ~2 x the point spacing or scan-line gaps count as holes.
    # (double [m], in [0.001, 1]; default 0.01)
    coverage_cell_m: 0.01
    # Gate: share of the fitted rectangle covered by points. (double, in [0, 1]; default 0.55)
    min_coverage: 0.55
    # Gate: inlier_count / points. (double, in [0, 1]; default 0.5)
    min_inlier_share: 0.5
    # Gate: face rectangle rotated in its plane against the pile axes. (double [deg], in (0, 45];
    # default 15)
    max_in_plane_deg: 15
    # Gate: face normal against the pile normal. (double [deg], in (0, 90]; default 30)
    max_tilt_deg: 30
    # Plane RMSE at which the flatness term of the confidence is 0.5. (double [m], in (0, inf);
    # default 0.003)
    confidence_rmse_m: 0.003
    # Faces refined in parallel; 0 = all cores. (int, in [0, 256]; default 0)
    threads: 0
  depth:
    # Measure the box depth on a visible top or side face; false = catalogue only. (bool; default
    # true)
    enabled: true
    # Deepest carton measured. (double [m], in (0.05, 3]; default 1)
    max_depth_m: 1
    # Candidates lie within this of the edge line, across the adjacent face's plane. (double [m], in
    # (0, 0.2]; default 0.02)
    band_m: 0.02
    # Candidates lie inside the front face's span less this on both ends. (double [m], in [0, 0.2];
    # default 0.02)
    span_margin_m: 0.02
    # Point and plane normals within this of the face's outward axis. (double [deg], in (0, 45];
    # default 20)
    max_normal_deg: 20
    # A ray is on the face when its range is within this of the plane crossing (6 x the range
    # noise). (double [m], in (0, 0.1]; default 0.005)
    ray_tolerance_m: 0.005
    # Fewer face points: the depth is not measured. (int, in [10, inf); default 150)
    min_points: 150
    # The rays must meet the face at least this steeply at its far end. (double [deg], in [0, 90);
    # default 10)
    min_view_deg: 10
    # A shorter extent is not a depth; below depth.max_depth_m. (double [m], in [0, 3); default
    # 0.08)
    min_depth_m: 0.08
    # The face must start within this behind the front plane. (double [m], in [0, 0.5]; default
    # 0.03)
    max_start_m: 0.03
    # A gap in depth larger than this ends the face. (double [m], in (0, 0.5]; default 0.015)
    max_gap_m: 0.015
    # The far end is the (1 - this) quantile of the depths. (double, in [0, 0.2); default 0.02)
    extent_quantile: 0.02
    # This many consecutive rays off the face end it. (int, in [1, inf); default 10)
    min_break_rays: 10
    # Far-edge test: rays crossing the plane up to this beyond the far end. (double [m], in (0,
    # 0.5]; default 0.015)
    far_band_m: 0.015
    # Far edge seen: at least this many open rays. (int, in [1, inf); default 5)
    min_open_rays: 5
    # Far edge seen: and this share of the classified rays. (double, in (0, 1]; default 0.6)
    min_open_share: 0.6
    # The plane solve uses at most this many points, evenly strided. (int, in [50, 20000]; default
    # 400)
    max_solve_points: 400
  picks:
    # Order in which boxes are offered. (enum: top_down|highest_first|nearest_first|left_to_right;
    # default top_down)
    policy: "top_down"
    # Never offer a box that something rests on. (bool; default true)
    respect_support: true
    # Rests-on: bottom-to-top edge gap at most this. (double [m], in [0, inf); default 0.04)
    support_gap_m: 0.04
    # Rests-on: horizontal overlap more than this. (double [m], in [0, inf); default 0.03)
    min_support_overlap_m: 0.03
    # top_down: top edges within this count as one row. (double [m], in [0, inf); default 0.05)
    row_band_m: 0.05
    # left_to_right: centres within this are one column. (double [m], in [0, inf); default 0.05)
    column_band_m: 0.05
    # nearest_first: pile-z within this counts as equally near. (double [m], in [0, inf); default
    # 0.03)
    depth_band_m: 0.03
    # Offer only faces whose centre lies in the workspace box (base frame if calibrated, else sensor
    # frame). (bool; default false)
    workspace_enabled: false
    # Workspace box: min x. (double [m], in [-1000, 1000]; default -10)
    workspace_min_x_m: -10
    # Workspace box: min y. (double [m], in [-1000, 1000]; default -10)
    workspace_min_y_m: -10
    # Workspace box: min z. (double [m], in [-1000, 1000]; default -10)
    workspace_min_z_m: -10
    # Workspace box: max x, above min x. (double [m], in [-1000, 1000]; default 10)
    workspace_max_x_m: 10
    # Workspace box: max y, above min y. (double [m], in [-1000, 1000]; default 10)
    workspace_max_y_m: 10
    # Workspace box: max z, above min z. (double [m], in [-1000, 1000]; default 10)
    workspace_max_z_m: 10
    # The suction area grown by edge_margin_m must fit inside the face. (bool; default true)
    gripper_check: true
    # Suction area along the face width. (double [m], in (0, inf); default 0.2)
    suction_width_m: 0.2
    # Suction area along the face height. (double [m], in (0, inf); default 0.15)
    suction_height_m: 0.15
    # Keeps the seal off the rounded edges. (double [m], in [0, inf); default 0.02)
    edge_margin_m: 0.02
    # Boxes below this confidence are not offered. (double, in [0, 1]; default 0.3)
    min_confidence: 0.3
  calibration:
    # Picks also in the robot base frame through T_base_sensor below. (bool; default false)
    enabled: false
    # T_base_sensor translation x. (double [m], in (-inf, inf); default 0)
    x_m: 0
    # T_base_sensor translation y. (double [m], in (-inf, inf); default 0)
    y_m: 0
    # T_base_sensor translation z. (double [m], in (-inf, inf); default 0)
    z_m: 0
    # T_base_sensor rotation quaternion w (normalised on use). (double, in (-inf, inf); default 1)
    qw: 1
    # Rotation quaternion x. (double, in (-inf, inf); default 0)
    qx: 0
    # Rotation quaternion y. (double, in (-inf, inf); default 0)
    qy: 0
    # Rotation quaternion z. (double, in (-inf, inf); default 0)
    qz: 0
# Box catalogue: the carton types of this cell. Faces matching none are not offered as
# picks (merged pairs, half boxes, sacks); a match gives the box depth. Empty: the gates
# fall back to detect.geometry.min/max_size_m.
# - {name: "A", width_m: 0.40, height_m: 0.30, depth_m: 0.30, tolerance_m: 0.02}
catalogue: []
# Named parameter sets (select per request, or by PLC recipe number in name order):
# NAME: {stage: {field: value}}, applied on top of detect.
parameter_sets: {}
# debug | info | warning | error. (string; default "info")
log_level: "info"
