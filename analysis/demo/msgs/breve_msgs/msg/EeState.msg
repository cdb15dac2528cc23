# End effector (camera frame) pose, its reference, and the camera's view of the target.
builtin_interfaces/Time stamp
float64[3] position       # EE (camera) position, world frame, m
float64[4] orientation    # EE attitude quaternion (x y z w)
float64[3] position_ref   # demanded EE position, world frame, m
float64[3] target         # inspection target, world frame, m
float64 camera_angle      # angle between the camera axis and the line of sight to the target, rad
bool target_in_fov        # camera_angle <= the camera's half field of view
float64 reach             # distance from the arm's shoulder to the EE, m
