# A command profile for checking π_L through the ROS stack (issue 12): lateral steps in trot, standing and walking.
# python -m lta_bringup.run sim --terrain h2 --script <this file> --speed 0; then judge falls from
# the recording (python -m lta_bringup.analyze). Each entry holds from t [s] on.
- {t: 0.0, vx: 0.0, vy: 0.0, wz: 0.0, gait: trot}
- {t: 2.0, vy: 0.2}
- {t: 6.0, vy: -0.2}
- {t: 10.0, vy: 0.4}
- {t: 14.0, vy: -0.4}
- {t: 18.0, vy: 0.0, vx: 0.5}
- {t: 20.0, vy: 0.3}
- {t: 24.0, vy: -0.3}
- {t: 28.0, vx: 0.0, vy: 0.0, gait: auto}
- {t: 31.0}
