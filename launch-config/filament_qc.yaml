# Parameters of the filament_qc node and of `filament-qc replay` (one file for both).
# Names are dotted paths (e.g. raster.pixel_size); lengths in metres, slopes dimensionless.
# Every value here equals the built-in default (checked by tests/params_file.rs).
filament_qc:
  ros__parameters:
    # Interlayer detector: "paper" (Mawas et al. 2023).
    method: paper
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
