# Generalized state of the free-flyer (base) + 7-DOF arm, in Pinocchio's conventions.
builtin_interfaces/Time stamp
# q = [base position (world, m) (3), base quaternion (x y z w) (4), arm joint angles (rad) (7)]
float64[14] q
# v = [base linear velocity (base frame, m/s) (3), base angular velocity omega_b (base frame, rad/s) (3), arm joint rates (rad/s) (7)]
float64[13] v
# the generalized velocity the controller commanded this step (before rate limits)
float64[13] v_cmd
