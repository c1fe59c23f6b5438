# Unimation PUMA 560, standard DH, kinematic and inertial data from Peter Corke's
# Robotics Toolbox (models/DH/Puma560.py, after Corke & Armstrong-Helouvry 1994).
# Base at the shoulder (d1 = 0, as in the MATLAB toolbox); motor inertia, gearing and friction left out.
name: "PUMA 560"
description: "The Unimation PUMA 560 six-axis arm in standard DH, with the kinematic and inertial parameters of Peter Corke's Robotics Toolbox; the base frame is at the shoulder. Link 1's mass is zero in that data set; only its inertia about the joint-1 axis (the y axis of frame 1) matters."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "0", alpha: "pi/2", d: "0", theta: "q1", limits: [-2.792527, 2.792527]}
  - {type: "R", q: "q2", a: "0.4318", alpha: "0", d: "0", theta: "q2", limits: [-1.919862, 1.919862]}
  - {type: "R", q: "q3", a: "0.0203", alpha: "-pi/2", d: "0.15005", theta: "q3", limits: [-2.356194, 2.356194]}
  - {type: "R", q: "q4", a: "0", alpha: "pi/2", d: "0.4318", theta: "q4", limits: [-4.642576, 4.642576]}
  - {type: "R", q: "q5", a: "0", alpha: "-pi/2", d: "0", theta: "q5", limits: [-1.745329, 1.745329]}
  - {type: "R", q: "q6", a: "0", alpha: "0", d: "0", theta: "q6", limits: [-4.642576, 4.642576]}
parameters: {g: 9.81}
links:
  - mass: "0"
    com: ["0", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0.35", "0"], ["0", "0", "0"]]
  - mass: "17.4"
    com: ["-0.3638", "0.006", "0.2275"]
    inertia: [["0.13", "0", "0"], ["0", "0.524", "0"], ["0", "0", "0.539"]]
  - mass: "4.8"
    com: ["-0.0203", "-0.0141", "0.070"]
    inertia: [["0.066", "0", "0"], ["0", "0.086", "0"], ["0", "0", "0.0125"]]
  - mass: "0.82"
    com: ["0", "0.019", "0"]
    inertia: [["0.0018", "0", "0"], ["0", "0.0013", "0"], ["0", "0", "0.0018"]]
  - mass: "0.34"
    com: ["0", "0", "0"]
    inertia: [["0.0003", "0", "0"], ["0", "0.0004", "0"], ["0", "0", "0.0003"]]
  - mass: "0.09"
    com: ["0", "0", "0.032"]
    inertia: [["0.00015", "0", "0"], ["0", "0.00015", "0"], ["0", "0", "0.00004"]]
bodies: []
gravity: ["0", "0", "-g"]
