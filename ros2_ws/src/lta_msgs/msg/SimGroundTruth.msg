# Simulator truth for ablations (pi_L without the estimator), analysis and replay.
# Leg order FL, FR, RL, RR.
std_msgs/Header header
geometry_msgs/Pose base_pose            # base pose in the world frame [m, quaternion world <- body]
geometry_msgs/Twist base_twist          # base velocity: linear in the world frame [m/s], angular in the body frame [rad/s]
geometry_msgs/Vector3 base_linear_velocity_body   # base linear velocity in the body frame [m/s]
float64 base_height                     # base height above the terrain directly below it [m]
float64[12] foot_position               # world-frame foot centres, [x, y, z] per leg [m]
bool[4] foot_contact                    # a foot touches the ground
float64[] qpos                          # MuJoCo qpos (7 free-joint + 12 joints)
float64[] qvel                          # MuJoCo qvel (6 free-joint + 12 joints)
string terrain                          # terrain name (flat, h1, h2, h3, steps, low_friction)
uint32 episode                          # incremented at every reset
bool fallen                             # base too low or too tilted: the robot has fallen
