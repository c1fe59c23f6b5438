# Planar 2R arm (textbook problem 8); the contract's example spec.
name: "Planar 2R"
description: "Two revolute links in a vertical x-y plane with gravity along -y (textbook problem 8). Both motors sit at their joints (direct drive), so theta2 = q2 is the angle of link 2 relative to link 1."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "l1", alpha: "0", d: "0", theta: "q1", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q2", a: "l2", alpha: "0", d: "0", theta: "q2", limits: [-3.14159, 3.14159]}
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
