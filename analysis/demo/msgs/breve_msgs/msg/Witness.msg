# Distance to singularity of the undamped maps, and what the two damped sites did this step.
builtin_interfaces/Time stamp
float64 s_min_j      # smallest singular value of the undamped J_oplus (arm columns)
float64 cond_j       # condition number of the undamped J_oplus
float64 s_min_g      # smallest singular value of the undamped Gamma (12x13)
float64 cond_g       # condition number of the undamped Gamma
float64 lambda_j     # Tikhonov lambda used at the J_oplus inverse (0 when exact)
float64 lambda_g     # Tikhonov lambda used in the Gamma velocity reconstruction
uint8 TIER_EXACT=0
uint8 TIER_TIKHONOV=1
uint8 TIER_HOLD=2
uint8 tier           # tier of the J_oplus inverse this step
