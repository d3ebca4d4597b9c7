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

# 1-based, bottom first (= Filament.index).
uint32 layer
# Planned top of the layer (the interlayer to the next one) above the bed, and the measured one.
float64 planned_top
float64 measured_top
# measured_top - planned_top.
float64 top_error
float64 planned_thickness
float64 measured_thickness
# measured_thickness - planned_thickness.
float64 thickness_error
float64 min_thickness
float64 max_thickness
float64 deviation_mean
float64 deviation_min
float64 deviation_max
float64 coverage
# Bitwise OR of the FLAG_* constants whose tolerance this layer exceeds.
uint16 flags
