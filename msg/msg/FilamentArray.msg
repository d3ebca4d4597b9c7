# The filaments extracted from one scan. header.stamp is the scan's stamp, header.frame_id the
# design frame. The face frame places face coordinates (u along the wall, v up from the bed,
# metres): p = face_origin + u * face_u_axis + v * face_v_axis.

std_msgs/Header header
# Design frame, metres.
geometry_msgs/Point face_origin
# Unit vectors in the design frame.
geometry_msgs/Vector3 face_u_axis
geometry_msgs/Vector3 face_v_axis
# Extent of the face along u and v, metres.
float64 face_width
float64 face_height
# The printing path's z minus the layer top (metres) the planned tops were computed with:
# fixed by plan.z_reference, or estimated from the scan when it is auto.
float64 path_z_offset
# Bottom first.
Filament[] filaments
