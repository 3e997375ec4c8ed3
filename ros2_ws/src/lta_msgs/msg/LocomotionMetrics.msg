# The paper's biomechanics gait-transition metrics (Methods, Biomechanics Gait Transition Metrics).
std_msgs/Header header
float64 cost_of_transport       # CoT = sum max(tau q_dot + 0.3 tau^2, 0) / (m g |v_cmd|) [-]
float64 torque_saturation       # tau_% = mean |tau / tau_lim| [-]
float64 external_work           # W_ext = sum over the gait cycle of (dE_k - dE_p) [J]
float64 contact_error           # c_avg_err = |c_err| / 4 [-]
float64 velocity_error          # |v_B - v_cmd| over (v_x, v_y, omega_z) [m/s, rad/s mixed]
float64 stability_error         # base tilt error |alpha R_B - alpha R_B_des| [-]
