# The filaments extracted from one scan. header.stamp is the scan's stamp, header.frame_id the
# design frame. The face frame places face coordinates (u along the wall, v up from the bed):
# p = face_origin + u * face_u_axis + v * face_v_axis.

std_msgs/Header header
geometry_msgs/Point face_origin
geometry_msgs/Vector3 face_u_axis
geometry_msgs/Vector3 face_v_axis
float64 face_width
float64 face_height
Filament[] filaments
