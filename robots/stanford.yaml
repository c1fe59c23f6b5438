# Stanford arm (Scheinman), standard DH as in Spong, Hutchinson & Vidyasagar; joint 3 is prismatic.
name: "Stanford arm"
description: "The Stanford arm: two revolute joints, a prismatic boom (joint 3, d3 = q3) and a spherical wrist, in Spong's standard DH table. Its Jacobian determinant is proportional to q3^2 sin(q2) sin(q5): singular with the boom parallel to the base z axis (sin q2 = 0) or with wrist axes 4 and 6 aligned (sin q5 = 0); q3 = 0 lies outside the joint limits."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "0", alpha: "-pi/2", d: "0", theta: "q1", limits: [-2.96706, 2.96706]}
  - {type: "R", q: "q2", a: "0", alpha: "pi/2", d: "d2", theta: "q2", limits: [-2.96706, 2.96706]}
  - {type: "P", q: "q3", a: "0", alpha: "0", d: "q3", theta: "0", limits: [0.3048, 1.27]}
  - {type: "R", q: "q4", a: "0", alpha: "-pi/2", d: "0", theta: "q4", limits: [-2.96706, 2.96706]}
  - {type: "R", q: "q5", a: "0", alpha: "pi/2", d: "0", theta: "q5", limits: [-1.570796, 1.570796]}
  - {type: "R", q: "q6", a: "0", alpha: "0", d: "d6", theta: "q6", limits: [-2.96706, 2.96706]}
parameters: {d2: 0.154, d6: 0.1, g: 9.81}
links:
  - mass: "9.29"   # base column, rotating about z0 (= -y1)
    com: ["0", "0.0175", "-0.1105"]
    inertia: [["0.276", "0", "0"], ["0", "0.255", "0"], ["0", "0", "0.071"]]
  - mass: "5.01"   # shoulder housing the boom slides through
    com: ["0", "0", "-0.05"]
    inertia: [["0.108", "0", "0"], ["0", "0.100", "0"], ["0", "0", "0.018"]]
  - mass: "4.25"   # 1 m boom, frame 3 at its front end
    com: ["0", "0", "-0.5"]
    inertia: [["0.36", "0", "0"], ["0", "0.36", "0"], ["0", "0", "0.006"]]
  - mass: "1.08"   # wrist
    com: ["0", "0", "0"]
    inertia: [["0.002", "0", "0"], ["0", "0.0015", "0"], ["0", "0", "0.0015"]]
  - mass: "0.63"
    com: ["0", "0", "0"]
    inertia: [["0.001", "0", "0"], ["0", "0.0008", "0"], ["0", "0", "0.0008"]]
  - mass: "0.51"   # tool flange
    com: ["0", "0", "-d6/2"]
    inertia: [["0.0006", "0", "0"], ["0", "0.0006", "0"], ["0", "0", "0.0003"]]
bodies: []
gravity: ["0", "0", "-g"]
