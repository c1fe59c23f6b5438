# Planar 3R arm: the planar 2R extended by a third link.
name: "Planar 3R"
description: "Three revolute links in a vertical x-y plane with gravity along -y, the planar 2R arm with one more link. Its planar Jacobian (x, y and the rotation about z) is square, with determinant l1 l2 sin(q2), so it is singular when the elbow is straight or folded."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "l1", alpha: "0", d: "0", theta: "q1", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q2", a: "l2", alpha: "0", d: "0", theta: "q2", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q3", a: "l3", alpha: "0", d: "0", theta: "q3", limits: [-3.14159, 3.14159]}
parameters: {l1: 1.0, l2: 0.8, l3: 0.5, m1: 1.0, m2: 1.0, m3: 0.5, lc1: 0.5, lc2: 0.4, lc3: 0.25, I1: 0.1, I2: 0.05, I3: 0.01, g: 9.81}
links:
  - mass: "m1"
    com: ["lc1 - l1", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I1"]]
  - mass: "m2"
    com: ["lc2 - l2", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I2"]]
  - mass: "m3"
    com: ["lc3 - l3", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I3"]]
bodies: []
gravity: ["0", "-g", "0"]
