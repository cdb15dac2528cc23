# Centre of mass of the whole system (base + arm): p_c moves when the arm slews. Not the base.
builtin_interfaces/Time stamp
float64[3] p_c        # world frame, m
float64[3] p_c_ref    # world frame, m
float64[3] v_c        # COM velocity (first block of y), world frame, m/s
float64[3] v_c_ref    # demanded COM velocity, world frame, m/s
