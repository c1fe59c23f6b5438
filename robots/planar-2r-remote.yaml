# Remotely driven planar 2R (textbook problem 7): q2 is the absolute angle of link 2.
name: "Planar 2R, remotely driven elbow"
description: "The planar 2R arm with both motors at the base, link 2 driven through a belt (textbook problem 7). The joint variable q2 is the absolute angle of link 2, so the DH table has theta2 = q2 - q1 and the inertia matrix loses its q-dependent diagonal terms."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "l1", alpha: "0", d: "0", theta: "q1", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q2", a: "l2", alpha: "0", d: "0", theta: "q2 - q1", limits: [-3.14159, 3.14159]}
parameters: {l1: 1.0, l2: 0.8, m1: 1.0, m2: 1.0, lc1: 0.5, lc2: 0.4, I1: 0.1, I2: 0.05, g: 9.81}
links:
  - mass: "m1"
    com: ["lc1 - l1", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I1"]]
  - mass: "m2"
    com: ["lc2 - l2", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I2"]]
bodies: []
gravity: ["0", "-g", "0"]
