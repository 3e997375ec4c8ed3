# The built-in demo of `python -m lta_bringup.run sim` (about 50 s of simulated time).
# Each entry holds from its time t [s] on; fields left out keep their previous value.
# vx, vy [m/s] and wz [rad/s] go to /cmd_vel; gait forces a gait on /lta/gait_override
# (a name: stand, trot, run, bound, pronk, limp, amble, hop), "auto" hands it back to the selector.
- {t: 0.0, vx: 0.0, vy: 0.0, wz: 0.0, gait: auto}   # stand
- {t: 3.0, vx: 0.5}                                  # walk (the selector picks trot)
- {t: 8.0, wz: 0.5}                                  # turn left while walking
- {t: 13.0, vx: 1.3, wz: 0.0}                        # speed up: the selector switches to run
- {t: 18.0, vx: 0.5, gait: trot}                     # each gait once, through the override
- {t: 22.0, gait: run}
- {t: 26.0, gait: bound}
- {t: 30.0, gait: pronk}
- {t: 34.0, gait: limp}
- {t: 38.0, gait: amble}
- {t: 42.0, gait: hop}
- {t: 46.0, vx: 0.0, gait: auto}                     # stop: back to stand
- {t: 50.0}
