# Collision pattern (c) of the paper (Fig. 5, Fig. 7c): the sphere C1 moves down at a constant
# 0.1 m/s onto a corner of the cuboid C2 (10 x 10 x 10 masses) resting on the floor; y_p = 1.06,
# b_p = 1.15 for both. Every mass of C1 starts at 0.1 m/s (the paper's 3.2), and a drive holds C1's
# centre of mass at that speed for 0.6 s (60 mm, past the corner), no mass held: the paper's
# "moves at a constant speed" (2.6.2); C1's initial kinetic energy alone could break 6 springs
# (docs/reproduction.md, "Drives").
# C2's bottom layer lies on the floor: its layers sit at multiples of L sqrt(2/3) = 8.165 mm and the
# lowest is 4 layers below its origin.
name: pattern_c
dt: 0.001
duration: 1.0
floor: {enabled: true, height: 0.0}
materials:
  paper: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.06, break_ratio: 1.15}
bodies:
  - name: C1
    material: paper
    shape: {sphere: {radius: 0.04}}
    position: [0.045, 0.035, 0.1185]
    velocity: [0, 0, -0.1]
    drive: {hold: center_of_mass, velocity: [0, 0, -0.1], duration: 0.6}
  - name: C2
    material: paper
    shape: {box: {masses: [10, 10, 10]}}
    position: [0, 0, 0.0326599]
