# sigma: the proprioceptive sensor vector of the paper (Methods, Policy Training).
# Leg/joint order: see lta_msgs/README.md (legs FL, FR, RL, RR; joints hip, thigh, calf).
std_msgs/Header header      # stamp = time of the measurement; frame_id = "base"
float64[3] gyro             # omega_B: base angular velocity, body frame [rad/s]
float64[3] accelerometer    # v_dot_B: specific force (acceleration minus gravity), body frame [m/s^2]
float64[12] q               # joint positions [rad]
float64[12] q_dot           # joint velocities [rad/s]
float64[12] tau             # joint torques applied [N m]
float64[4] foot_force       # f_grf: normal ground reaction force per foot [N], >= 0
