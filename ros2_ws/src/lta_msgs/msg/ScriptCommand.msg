# One control tick of a command script: the velocity command and the scripted gait for that tick.
# The script player sends each tick ahead of time (latched), so in lockstep every node uses the
# same command at the same tick; the gait selector is where it enters the stack.
std_msgs/Header header          # stamp = the control tick this command is for
float64[3] velocity_command     # [v_x, v_y, omega_z] [m/s, m/s, rad/s]
uint8 gait                      # GaitCommand id to force, or GaitCommand.AUTO to let the selector choose
