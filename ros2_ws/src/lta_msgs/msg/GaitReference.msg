# beta_L and beta_G of the bio-inspired gait scheduler (Methods, Bio-inspired Gait Scheduler).
# beta_L = [contact_ref, foot_x_ref, foot_y_ref, foot_z_ref] (16 values);
# beta_G = [contact_ref, foot_z_ref, omega_stab, in_transition] (10 values).
# Leg order FL, FR, RL, RR.
std_msgs/Header header
bool[4] contact_ref             # c_ref: reference contact, true = stance
float64[4] foot_x_ref           # p_x_ref: reference foot position x, base-yaw frame, from the base [m]
float64[4] foot_y_ref           # p_y_ref: reference foot position y, base-yaw frame, from the base [m]
float64[4] foot_z_ref           # p_z_ref: reference foot height above the stance-foot ground [m]
float64[4] phase                # phi_i in [0, 1): per-leg gait phase [-]
uint8 gait                      # current gait id (GaitCommand constants)
uint8 target_gait               # gait being transitioned to (== gait when not in transition)
bool in_transition              # kappa: a gait transition is running
float64 transition_progress     # progress of the running transition in [0, 1] [-]
float64 omega_stab              # Omega_stab = g / (h f^2) of the current (blended) gait [-]
float64[3] velocity_command     # [v_x, v_y, omega_z] this reference was built for (after the limits)
