# SCARA arm in modified (Craig) DH: row i gives a_{i-1}, alpha_{i-1}, d_i, theta_i.
# alpha_2 = pi turns z3 downward, so the quill (joint 3) moves down as q3 grows.
name: "SCARA"
description: "A four-axis SCARA arm (R R P R) in modified (Craig) DH, where row i gives a_{i-1}, alpha_{i-1}, d_i, theta_i. The twist alpha_2 = pi points z3 down, so the quill descends as q3 grows and joint 4 turns about the downward axis; the arm is singular when the elbow is straight (sin q2 = 0)."
convention: "modified"
joints:
  - {type: "R", q: "q1", a: "0", alpha: "0", d: "d1", theta: "q1", limits: [-2.96706, 2.96706]}
  - {type: "R", q: "q2", a: "l1", alpha: "0", d: "0", theta: "q2", limits: [-2.61799, 2.61799]}
  - {type: "P", q: "q3", a: "l2", alpha: "pi", d: "q3", theta: "0", limits: [0.0, 0.2]}
  - {type: "R", q: "q4", a: "0", alpha: "0", d: "0", theta: "q4", limits: [-3.14159, 3.14159]}
parameters: {d1: 0.4, l1: 0.35, l2: 0.3, g: 9.81}
links:
  - mass: "4.0"   # inner arm, frame 1 at joint 1
    com: ["l1/2", "0", "0"]
    inertia: [["0.004", "0", "0"], ["0", "0.0408", "0"], ["0", "0", "0.0408"]]
  - mass: "3.0"   # outer arm, frame 2 at joint 2
    com: ["l2/2", "0", "0"]
    inertia: [["0.003", "0", "0"], ["0", "0.0225", "0"], ["0", "0", "0.0225"]]
  - mass: "1.0"   # 0.3 m quill, frame 3 at its lower end, z3 down
    com: ["0", "0", "-0.15"]
    inertia: [["0.00756", "0", "0"], ["0", "0.00756", "0"], ["0", "0", "0.0001125"]]
  - mass: "0.3"   # tool flange
    com: ["0", "0", "0.02"]
    inertia: [["0.0003", "0", "0"], ["0", "0.0003", "0"], ["0", "0", "0.0004"]]
bodies: []
gravity: ["0", "0", "-g"]
