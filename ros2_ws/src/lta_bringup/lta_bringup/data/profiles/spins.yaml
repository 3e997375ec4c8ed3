# A command profile for checking π_L through the ROS stack (issue 12): spins in place and while walking, both ways.
# python -m lta_bringup.run sim --terrain h2 --script <this file> --speed 0; then judge falls from
# the recording (python -m lta_bringup.analyze). Each entry holds from t [s] on.
- {t: 0.0, vx: 0.0, vy: 0.0, wz: 0.0, gait: auto}
- {t: 2.0, wz: 1.0}
- {t: 7.0, wz: -1.0}
- {t: 12.0, vx: 0.5, wz: 1.0}
- {t: 17.0, wz: -1.0}
- {t: 22.0, vx: 1.5, wz: 0.8}
- {t: 26.0, wz: -0.8}
- {t: 30.0, vx: 0.0, wz: 0.0}
- {t: 33.0}
