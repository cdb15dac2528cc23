# The free-flyer body (spacecraft base): its pose, rate and attitude error.
builtin_interfaces/Time stamp
float64[3] position       # base origin, world frame, m
float64[4] orientation    # base attitude quaternion (x y z w)
float64[3] omega_b        # base angular velocity, base frame, rad/s
float64[3] omega_b_ref    # demanded base angular velocity, rad/s
float64 pointing_angle    # angle between the base pointing axis and its reference, rad
float64 z_b               # base attitude error versine: 1 - cos(pointing_angle)
