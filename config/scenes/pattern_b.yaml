# Collision pattern (b) of the paper (Fig. 5, Fig. 7b): the sphere B2 moves at a constant 1.0 m/s
# into the sphere B1; y_p = 1.01, b_p = 1.08 for both. Every mass of B2 starts at 1.0 m/s (the
# paper's 3.2), and a drive holds B2's centre of mass at that speed, no mass held: the paper's
# "moves at a constant speed" (2.6.2; docs/reproduction.md, "Drives").
name: pattern_b
dt: 0.001
duration: 0.2
floor: {enabled: false}
materials:
  paper: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.01, break_ratio: 1.08}
bodies:
  - name: B1
    material: paper
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0]
  - name: B2
    material: paper
    shape: {sphere: {radius: 0.04}}
    position: [0.085, 0, 0]
    velocity: [-1.0, 0, 0]
    drive: {hold: center_of_mass, velocity: [-1.0, 0, 0]}
