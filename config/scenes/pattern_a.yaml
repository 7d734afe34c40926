# Collision pattern (a) of the paper (Fig. 5, Fig. 7a): the small sphere A1 (r = 0.011 m, 13
# masses) moves at a constant 0.3 m/s into the sphere A2 (r = 0.04 m, 381 masses); y_p = 1.12,
# b_p = 1.17 for both. Every mass of A1 starts at 0.3 m/s (the paper's 3.2), and a drive holds A1's
# centre of mass at that speed, no mass held: the paper's "moves at a constant speed" (2.6.2); with
# its initial velocity alone A1 bounces back (docs/reproduction.md, "Drives").
name: pattern_a
dt: 0.001
duration: 0.5
floor: {enabled: false}
materials:
  paper: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.12, break_ratio: 1.17}
bodies:
  - name: A1
    material: paper
    shape: {sphere: {radius: 0.011}}
    position: [-0.06, 0, 0]
    velocity: [0.3, 0, 0]
    drive: {hold: center_of_mass, velocity: [0.3, 0, 0]}
  - name: A2
    material: paper
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0]
