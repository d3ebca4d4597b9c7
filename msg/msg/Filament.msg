# One printed filament (layer) on the scanned face: the region between its lower and upper
# boundary. Lengths in metres; deviations are signed cloud-to-mesh distances to the design
# (positive = outside the material, towards the scanner).

# 1-based, bottom first; filament k is planned layer k.
uint32 index
# Mean height of the filament's centre line above the print bed.
float64 mean_height
float64 mean_thickness
float64 min_thickness
float64 max_thickness
float64 deviation_mean
float64 deviation_min
float64 deviation_max
# Fraction of the filament's pixels that were measured (not hole-filled).
float64 coverage
# Boundary polylines in the design frame (header.frame_id of the FilamentArray), along the wall.
geometry_msgs/Point[] lower
geometry_msgs/Point[] upper
