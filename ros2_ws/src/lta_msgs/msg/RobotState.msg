# s: the estimated robot state of the paper (Locomotion Policy), s in R^50 =
# [gravity_body, q, omega_body, q_dot, v_body, base_height, tau, contact].
# Leg/joint order: see lta_msgs/README.md.
std_msgs/Header header                  # stamp = stamp of the SensorState it was estimated from
float64[3] gravity_body                 # alpha R_B^T: unit world z axis expressed in the body frame [-]
float64[12] q                           # joint positions [rad]
float64[3] omega_body                   # base angular velocity, body frame [rad/s]
float64[12] q_dot                       # joint velocities [rad/s]
float64[3] v_body                       # base linear velocity, body frame [m/s]
float64 base_height                     # z_B: base height above the ground under the stance feet [m]
float64[12] tau                         # joint torques [N m]
bool[4] contact                         # c: estimated foot contact, true = stance
geometry_msgs/Quaternion orientation    # estimated base orientation, world <- body (yaw unobservable, drifts)
bool valid                              # false while the estimate is lost (a filter failure, or no finite sample
                                        # yet) until it has converged again: pi_L must not act on it. True while
                                        # the filter converges after an episode reset (the robot spawned at rest)
