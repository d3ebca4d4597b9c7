# One printed filament (layer) on the scanned face: the region between its lower and upper
# boundary. Lengths in metres; deviations are signed cloud-to-mesh distances to the design
# (positive = outside the material, towards the scanner).

# 1-based, bottom first (the order found on the scan; planned_layer says which layer it is).
uint32 index
# Mean height of the filament's centre line above the print bed, metres.
float64 mean_height
# Mean, minimum and maximum of upper - lower along the wall, metres.
float64 mean_thickness
float64 min_thickness
float64 max_thickness
# Mean, minimum and maximum deviation from the design inside the filament, metres.
float64 deviation_mean
float64 deviation_min
float64 deviation_max
# Fraction (0..1) of the filament's pixels that were measured (not hole-filled).
float64 coverage
# Fraction (0..1) of the filament's edges seen rather than bridged: the lower of its two edges'
# confidences, an edge's being the fraction of its length where the interlayer groove was
# visible (the print bed and the material top are measured directly and count as 1).
float64 confidence
# 1-based planned layer the filament was matched to (LayerQuality.layer of its quality entry).
uint32 planned_layer
# Bitwise OR of the LayerQuality FLAG_* constants of its planned layer.
uint16 flags
# Boundary polylines in the design frame (header.frame_id of the FilamentArray), metres, along
# the wall (u increasing).
geometry_msgs/Point[] lower
geometry_msgs/Point[] upper
# 1-sigma uncertainty of each point of lower / upper across the wall's height, metres; one per
# point, empty when the method gives none.
float64[] lower_sigma
float64[] upper_sigma
# Spans along the wall where the lower / upper edge was bridged, not measured (its interlayer
# groove was not visible): flat [u0, u1, u0, u1, ...], metres along the face (face u, see
# FilamentArray); empty when the edge was seen throughout.
float64[] lower_bridged
float64[] upper_bridged
