# Planned versus measured geometry of one layer, for the path planner. Metres; NaN where a
# value could not be measured (the layer was not found on the scan).

uint16 FLAG_NOT_FOUND = 1
uint16 FLAG_THICKNESS = 2
uint16 FLAG_HEIGHT = 4
uint16 FLAG_DEVIATION = 8
uint16 FLAG_LOW_COVERAGE = 16
# An edge was bridged where its interlayer groove was not visible (discontinuous filament).
uint16 FLAG_DISCONTINUOUS = 32
# The 95th percentile of the deviation exceeds the bulge tolerance (material bulging out).
uint16 FLAG_BULGING = 64

# 1-based planned layer, bottom first (= Filament.planned_layer).
uint32 layer
# Planned top of the layer (the interlayer to the next one) above the bed, and the measured one
# (mean along the wall), metres.
float64 planned_top
float64 measured_top
# measured_top - planned_top, metres.
float64 top_error
# Planned layer height and the measured mean thickness, metres.
float64 planned_thickness
float64 measured_thickness
# measured_thickness - planned_thickness, metres.
float64 thickness_error
# Thinnest and thickest along the wall, metres.
float64 min_thickness
float64 max_thickness
# Mean, minimum and maximum deviation from the design (positive = outside), metres.
float64 deviation_mean
float64 deviation_min
float64 deviation_max
# Fraction (0..1) of the layer's pixels that were measured (not hole-filled).
float64 coverage
# Bitwise OR of the FLAG_* constants whose tolerance this layer exceeds.
uint16 flags
