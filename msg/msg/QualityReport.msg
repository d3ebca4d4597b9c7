# Per-layer print quality of one scan. header.stamp is the scan's stamp, header.frame_id the
# design frame.

std_msgs/Header header
# Number of layers in the plan, and of those a filament was found for.
uint32 planned_layers
uint32 measured_layers
# Top of the printed material on the face above the bed, metres.
float64 material_top
# The printing path's z minus the layer top (metres) the planned tops were computed with:
# fixed by plan.z_reference, or estimated from the scan when it is auto.
float64 path_z_offset
# Tolerances the flags were computed with: thickness, height and deviation in metres,
# min_coverage a fraction (0..1) of the whole map's measured density.
float64 thickness_tolerance
float64 height_tolerance
float64 deviation_tolerance
float64 min_coverage
# Bitwise OR of the layers' flags.
uint16 flags
# One per planned layer, bottom first.
LayerQuality[] layers
# 1-based planned layers below the material top that no filament was found for
# (the layers flagged FLAG_NOT_FOUND).
uint32[] missing_layers
# Conditions a person should know about (sparse sampling, lines not found...).
string[] warnings
