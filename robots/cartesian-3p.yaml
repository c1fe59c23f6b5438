# Three-link Cartesian manipulator (textbook problem 5); joint variables d1, d2, d3.
name: "Cartesian 3P"
description: "Three prismatic joints along mutually perpendicular axes (textbook problem 5); d1 moves vertically along z0, d2 along y0 and d3 along x0. The Jacobian has constant rank 3 in position, so there is no singular configuration."
convention: "standard"
joints:
  - {type: "P", q: "d1", a: "0", alpha: "-pi/2", d: "d1", theta: "0", limits: [0.0, 1.0]}
  - {type: "P", q: "d2", a: "0", alpha: "pi/2", d: "d2", theta: "pi/2", limits: [0.0, 1.0]}
  - {type: "P", q: "d3", a: "0", alpha: "0", d: "d3", theta: "-pi/2", limits: [0.0, 1.0]}
parameters: {m1: 5.0, m2: 3.0, m3: 2.0, g: 9.81}
links:
  # each slide is a 0.5 m beam whose front end carries frame i; com 0.25 m behind it along z_i
  - mass: "m1"
    com: ["0", "0", "-0.25"]
    inertia: [["0.11", "0", "0"], ["0", "0.11", "0"], ["0", "0", "0.01"]]
  - mass: "m2"
    com: ["0", "0", "-0.25"]
    inertia: [["0.065", "0", "0"], ["0", "0.065", "0"], ["0", "0", "0.005"]]
  - mass: "m3"
    com: ["0", "0", "-0.25"]
    inertia: [["0.043", "0", "0"], ["0", "0.043", "0"], ["0", "0", "0.003"]]
bodies: []
gravity: ["0", "0", "-g"]
