# The paper's slide example: either robot visits goals 1-4 (split between them as the planner
# likes), then both visit goal 5. Straight-line costs; R2 is faster than R1.
name: slide-example
robots:
  - {name: R1, position: [0.0, 0.0], speed: 1.0}
  - {name: R2, position: [30.0, 0.0], speed: 1.5}
goals:
  - {name: G1, position: [5.0, 12.0]}
  - {name: G2, position: [12.0, 20.0]}
  - {name: G3, position: [24.0, 18.0]}
  - {name: G4, position: [33.0, 10.0]}
  - {name: G5, position: [18.0, 30.0]}
mission: "(R1 | R2)(G1 & G2 & G3 & G4) -> (R1 & R2)(G5)"
metric: minmax
