# Five-bar parallelogram linkage (textbook problem 7), q1, q2 the two base-driven absolute angles.
# Serial chain: link 1 (angle q1), then link 4 (angle q2) to the far corner (frame 2).
# Closing links 2 (angle q2, from the base) and 3 (angle q1) are extra bodies.
# Links 1 and 3 are parallel (l3 = l1), links 2 and 4 are parallel (l4 = l2).
name: "Five-bar parallelogram"
description: "Spong's five-bar parallelogram linkage, a closed chain with both motors at the base; q1 and q2 are the absolute angles of links 1 and 2 (textbook problem 7). The coupling d12 = (m3 lc3 l2 - m4 lc4 l1) cos(q2 - q1) vanishes, and the equations decouple, when m3 lc3 l2 = m4 lc4 l1 (with these defaults, try lc4 = 0.2)."
convention: "standard"
joints:
  - {type: "R", q: "q1", a: "l1", alpha: "0", d: "0", theta: "q1", limits: [-3.14159, 3.14159]}
  - {type: "R", q: "q2", a: "l4", alpha: "0", d: "0", theta: "q2 - q1", limits: [-3.14159, 3.14159]}
parameters:
  l1: 0.6
  l2: 0.3
  l3: 0.6
  l4: 0.3
  lc1: 0.3
  lc2: 0.15
  lc3: 0.3
  lc4: 0.1
  m1: 2.0
  m2: 1.0
  m3: 2.0
  m4: 1.5
  I1: 0.06
  I2: 0.0075
  I3: 0.06
  I4: 0.02
  g: 9.81
links:
  - mass: "m1"   # link 1: com lc1 along link 1 from the base
    com: ["lc1 - l1", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I1"]]
  - mass: "m4"   # link 4: com lc4 behind the joint at the end of link 1 (counterweight side)
    com: ["-l4 - lc4", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I4"]]
bodies:
  - name: "link 2"
    frame: 0
    chain:
      - {a: "l2", alpha: "0", d: "0", theta: "q2"}
    mass: "m2"
    com: ["lc2 - l2", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I2"]]
  - name: "link 3"
    frame: 0
    chain:
      - {a: "l2", alpha: "0", d: "0", theta: "q2"}
      - {a: "l3", alpha: "0", d: "0", theta: "q1 - q2"}
    mass: "m3"
    com: ["lc3 - l3", "0", "0"]
    inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I3"]]
gravity: ["0", "-g", "0"]
