# Collision pattern (d) of the paper (Fig. 5, Fig. 7d): the sphere D1 moves down at a constant
# 0.3 m/s onto the sphere D2 resting on the floor; y_p = 1.02, b_p = 1.05 for both, D2 harder
# (k1 = 100 N/m, k2 = 1.0 N/m). Every mass of D1 starts at 0.3 m/s (the paper's 3.2), and a drive
# holds D1's centre of mass at that speed for 0.15 s (45 mm), no mass held: the paper's "moves at
# a constant speed" (2.6.2); D1's initial kinetic energy alone could break at most a quarter of its
# springs (docs/reproduction.md, "Drives"). D1 comes down 10 mm off D2's axis (a perfectly centred
# impact gives no reason to rotate; the paper's D2 rotates).
name: pattern_d
dt: 0.001
duration: 0.5
floor: {enabled: true, height: 0.0}
materials:
  soft: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.02, break_ratio: 1.05}
  hard: {mass: 1.0e-4, k1: 100, k2: 1.0, gamma: 0.01, yield_ratio: 1.02, break_ratio: 1.05}
bodies:
  - name: D1
    material: soft
    shape: {sphere: {radius: 0.04}}
    position: [0.01, 0, 0.1030]
    velocity: [0, 0, -0.3]
    drive: {hold: center_of_mass, velocity: [0, 0, -0.3], duration: 0.15}
  - name: D2
    material: hard
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0.0326599]
