# Per-layer print quality of one scan. header.stamp is the scan's stamp, header.frame_id the
# design frame.

std_msgs/Header header
uint32 planned_layers
uint32 measured_layers
# Top of the printed material on the face above the bed.
float64 material_top
# Tolerances the flags were computed with.
float64 thickness_tolerance
float64 height_tolerance
float64 deviation_tolerance
float64 min_coverage
# Bitwise OR of the layers' flags.
uint16 flags
LayerQuality[] layers
# Conditions a person should know about (sparse sampling, lines not found...).
string[] warnings
