# Joint PD targets: tau = kp (position - q) - kd q_dot, applied by the bridge at the PD rate.
# Joint order: see lta_msgs/README.md. position must hold exactly 12 finite values.
std_msgs/Header header
float64[] position      # q*: target joint positions [rad], 12 values
float64 kp              # proportional gain [N m/rad] (the paper uses 25)
float64 kd              # derivative gain [N m s/rad] (the paper uses 1)
