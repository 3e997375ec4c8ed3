# Gamma: a gait request, from the gait-selection policy, a rule, or a user override.
# Gait ids in the paper's order; the Python gait table (lta_bgs) is tested against these.
uint8 STAND=0
uint8 TROT=1
uint8 RUN=2
uint8 BOUND=3
uint8 PRONK=4
uint8 LIMP=5
uint8 AMBLE=6
uint8 HOP=7
uint8 AUTO=255          # on the override topic: release the override back to the selector

uint8 SOURCE_POLICY=0   # learned gait-selection policy pi_G
uint8 SOURCE_OVERRIDE=1 # a user or script forcing a gait
uint8 SOURCE_RULE=2     # a rule-based selector (e.g. Froude thresholds, fixed gait)

std_msgs/Header header          # stamp = the control tick it was chosen for
uint8 gait
uint8 source
float64[3] velocity_command     # [v_x, v_y, omega_z] the gait was chosen for [m/s, m/s, rad/s]
