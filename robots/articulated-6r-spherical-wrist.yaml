# Three-link articulated (elbow) arm with a spherical wrist (textbook problem 6).
name: "Articulated 6R with spherical wrist"
description: "An elbow manipulator (shoulder height d1, upper arm a2, forearm a3) followed by a spherical wrist with tool length d6 (textbook problem 6). Its singularities split into arm singularities (s3 = 0, or a2 c2 + a3 c23 = 0) and the wrist singularity s5 = 0."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "0", alpha: "pi/2", d: "d1", theta: "q1", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q2", a: "a2", alpha: "0", d: "0", theta: "q2", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q3", a: "a3", alpha: "0", d: "0", theta: "q3", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q4", a: "0", alpha: "-pi/2", d: "0", theta: "q4", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q5", a: "0", alpha: "pi/2", d: "0", theta: "q5", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q6", a: "0", alpha: "0", d: "d6", theta: "q6", limits: [-3.14159, 3.14159]}
parameters: {d1: 0.4, a2: 0.5, a3: 0.4, d6: 0.1, g: 9.81}
links:
  - mass: "5.0"   # base column, below frame 1 along -y1
    com: ["0", "-d1/2", "0"]
    inertia: [["0.0747", "0", "0"], ["0", "0.016", "0"], ["0", "0", "0.0747"]]
  - mass: "4.0"   # upper arm
    com: ["-a2/2", "0", "0"]
    inertia: [["0.005", "0", "0"], ["0", "0.0858", "0"], ["0", "0", "0.0858"]]
  - mass: "3.0"   # forearm
    com: ["-a3/2", "0", "0"]
    inertia: [["0.0024", "0", "0"], ["0", "0.0412", "0"], ["0", "0", "0.0412"]]
  - mass: "1.0"   # wrist
    com: ["0", "0", "0"]
    inertia: [["0.002", "0", "0"], ["0", "0.002", "0"], ["0", "0", "0.002"]]
  - mass: "0.8"
    com: ["0", "0", "0"]
    inertia: [["0.001", "0", "0"], ["0", "0.001", "0"], ["0", "0", "0.001"]]
  - mass: "0.3"   # tool flange
    com: ["0", "0", "-d6/2"]
    inertia: [["0.0003175", "0", "0"], ["0", "0.0003175", "0"], ["0", "0", "0.000135"]]
bodies: []
gravity: ["0", "0", "-g"]
