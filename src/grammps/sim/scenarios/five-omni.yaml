name: five-omni
description: >
  Five omnidirectional robots, eighteen goals, a field of rocks nobody has seen: an MTSP,
  "(R1 | R2 | R3 | R4 | R5)(G1 & ... & G18)", replanned as the rocks are found (the paper's
  figure 6).
seed: 6
world:
  size: [50, 50]
  resolution: 0.25
  clutter: {count: 70, radius: [0.5, 1.6], clearance: 2.5}
robots:
  - {name: R1, position: [3, 5], heading: 0, kind: omni, speed: 1.5}
  - {name: R2, position: [3, 15], heading: 0, kind: omni, speed: 1.5}
  - {name: R3, position: [3, 25], heading: 0, kind: omni, speed: 1.5}
  - {name: R4, position: [3, 35], heading: 0, kind: omni, speed: 1.5}
  - {name: R5, position: [3, 45], heading: 0, kind: omni, speed: 1.5}
goals:
  - {name: G1, position: [12, 6]}
  - {name: G2, position: [22, 4]}
  - {name: G3, position: [35, 7]}
  - {name: G4, position: [46, 5]}
  - {name: G5, position: [14, 17]}
  - {name: G6, position: [27, 14]}
  - {name: G7, position: [40, 16]}
  - {name: G8, position: [11, 28]}
  - {name: G9, position: [24, 25]}
  - {name: G10, position: [37, 27]}
  - {name: G11, position: [47, 24]}
  - {name: G12, position: [16, 37]}
  - {name: G13, position: [30, 35]}
  - {name: G14, position: [44, 36]}
  - {name: G15, position: [10, 46]}
  - {name: G16, position: [22, 45]}
  - {name: G17, position: [35, 45]}
  - {name: G18, position: [46, 46]}
mission: >
  (R1 | R2 | R3 | R4 | R5)(G1 & G2 & G3 & G4 & G5 & G6 & G7 & G8 & G9 & G10 & G11 & G12 & G13
  & G14 & G15 & G16 & G17 & G18)
sim:
  map_resolution: 0.5
  goal_tolerance: 0.8
  mission_period: 6.0
  path_period: 1.0
  caution: 0.75
