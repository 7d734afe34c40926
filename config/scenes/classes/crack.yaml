# Drop test (Fig. 4) with (y_p, b_p) = (1.04, 1.08): y_p fairly large: a few broken springs where the impact
# concentrates, yielded springs around them, the shape kept (about 5 % broken, shape change 0.005).
# Checked by tests/app/test_scenes.cpp: this scene must end as "crack".
name: crack
dt: 0.001
duration: 1.0
floor: {enabled: true, height: 0.0}
materials:
  ball: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.04, break_ratio: 1.08}
bodies:
  - name: ball
    material: ball
    spacing: 0.01
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0.045]
    velocity: [0, 0, -0.6]
