# Parameters of the filament_qc node and of `filament-qc replay` (one file for both).
# Names are dotted paths (e.g. raster.pixel_size); lengths in metres, slopes dimensionless.
# Every value here equals the built-in default (checked by tests/params_file.rs).
filament_qc:
  ros__parameters:
    # Interlayer detector: "profile" (groove troughs, adaptive windows, tracked across the
    # width) or "paper" (Mawas et al. 2023: Canny + 1x3 opening + MSAC in fixed windows).
    method: profile
    design:
      # Design mesh (STL/OBJ/PLY, metres, design frame). Empty: given with --design.
      path: ""
    topics:
      scan: /scan
      path: /printing_path
      tf_static: /tf_static
      tf: /tf
    frames:
      # Frame of the design model and the printing path.
      design: wall
      # Fallback scanner pose in the design frame [x, y, z, qx, qy, qz, qw] when no tf arrives.
      static_scanner_pose: []
      # Where the scanner stood [x, y, z] in the design frame, for a registered or merged cloud
      # whose frame is not the scanner's. Empty: the origin of the scan's frame.
      viewpoint: []
    registration:
      # Correct the scanner pose's height, pitch and roll from the floor around the wall.
      bed_refine: true
      # Floor points: within bed_band of the bed plane, bed_margin..bed_radius from the wall.
      bed_band: 0.03
      bed_margin: 0.05
      bed_radius: 1.5
      bed_min_points: 500
      # Larger corrections are not registration errors and are not applied.
      max_tilt_deg: 1.0
      max_offset: 0.02
    c2m:
      # Points farther than this from the scanned face are not part of the wall.
      max_distance: 0.05
    raster:
      # Deviation-map pixel on the face.
      pixel_size: 0.001
      # Holes up to this far from measured pixels are filled by nearest neighbour.
      max_fill_distance: 0.02
      # A row is printed material when measured at least this fraction as densely as a typical one.
      min_row_coverage: 0.3
      # method profile: the pixel grows to this fraction of the scan's point spacing where the
      # scan is sparser (0: always pixel_size). 0.5 halves a sparse scan's cost, but the
      # boundary sigmas do not account for the coarser pixel yet.
      pixel_spacing_fraction: 0.0
    denoise:
      # Bilateral filter sigmas: spatial (metres on the face) and range (metres of deviation).
      sigma_space: 0.003
      sigma_range: 0.002
    edges:
      # Canny hysteresis thresholds on the deviation slope.
      canny_low: 0.05
      canny_high: 0.15
      # Horizontal opening kernel length in pixels (the paper's 1x3).
      opening_length: 3
    lines:
      # MSAC inlier threshold (distance from the line).
      msac_threshold: 0.002
      msac_iterations: 300
      seed: 1
      # A line is accepted when its inliers cover this fraction of the wall width.
      min_inlier_fraction: 0.2
      # Stretches at least this long without inliers are reported as bridged (discontinuous).
      min_gap_length: 0.04
    profile:
      # Width of the column bands whose median vertical profiles are tracked across the wall.
      band_width: 0.005
      # Half-widths at which a row is compared with its neighbours to measure trough depth.
      groove_scales: [0.002, 0.004, 0.008, 0.016]
      # Bands this close to the wall ends (material bulking) stay out of the global profile.
      end_margin: 0.06
      # Next boundary searched within +-search x layer height around one layer above the last.
      search: 0.45
      # Gaussian prior on that prediction, as a fraction of the layer height.
      prior_sigma: 0.3
      # Tracking window across the width, +-track x layer height.
      track: 0.3
      # Trough depth (metres) below which a groove counts as not seen (bridged and flagged).
      min_strength: 0.0005
      # Tracking smoothness (penalty per squared pixel step between bands).
      smoothness: 0.05
      # Not seen where the trough is shallower than this fraction of its median depth.
      fade_fraction: 0.55
      # Fades shorter than this (after joining those closer than it) are not flagged.
      min_fade_length: 0.04
    # ---- Live node only (the replay reads plan.layer_z_tolerance too) ----
    # Stamps of logs and diagnostics follow /clock (results always carry the scan's stamp).
    use_sim_time: false
    qos:
      scan:
        # "reliable" or "best_effort" (a best-effort scanner driver needs best_effort).
        reliability: reliable
        # History depth of the scan reader.
        depth: 2
    dds:
      # Requested SO_RCVBUF in bytes; Linux caps it at net.core.rmem_max (see docs/node.md).
      socket_receive_buffer: 33554432
    worker:
      # Scans waiting for the worker while it processes one; when full, one is dropped and
      # counted in /diagnostics (queue_drops).
      queue_length: 1
      # Which scan is dropped: "latest" keeps the newest (the oldest waiting one is dropped),
      # "oldest" keeps the waiting ones (the new one is dropped).
      queue_policy: latest
      # Publish ~/deviation_map (sensor_msgs/Image, 32FC1, several MB per scan).
      publish_deviation_map: true
    plan:
      # Printing-path poses closer than this in z belong to one layer.
      layer_z_tolerance: 0.005
      # What a layer's z on the path is (ROS does not define it): auto (estimated from each
      # scan, reported as path_z_offset), top, centre, or path z minus layer top in metres,
      # quoted (e.g. "0.1" for a tool centre point 100 mm above the material).
      z_reference: auto
    quality:
      # A layer is flagged when |measured - planned| thickness, interlayer height or mean
      # deviation from the design exceeds these, or when it is measured less than min_coverage
      # times as densely as the whole deviation map.
      thickness_tolerance: 0.005
      height_tolerance: 0.005
      deviation_tolerance: 0.01
      min_coverage: 0.5
      # Flagged as bulging when the 95th percentile of its deviation exceeds this.
      bulge_tolerance: 0.015
    diagnostics:
      # Receive-to-publish time (s) above which /diagnostics warns.
      max_processing_time: 1.0
      # Seconds without a scan (since the last one, or since start-up) after which the status
      # published every second warns "no scan for N s"; 0 = off. Off by default: scans come as
      # the print goes (a TLS scan per layer may be minutes to an hour apart), so set it to a
      # little more than the cell's longest layer time, e.g. 600 for a 10 min layer cycle.
      max_scan_age: 0.0
    waiting:
      # A scan that arrives before its transform or the printing path is held this many
      # seconds (0: fail at once), at most max_scans at a time; then it fails naming what is missing.
      timeout: 30.0
      max_scans: 2
