# Drop test (Fig. 4) with (y_p, b_p) = (1.2, 1.3): y_p large: no spring leaves the elastic range.
# Checked by tests/app/test_scenes.cpp: this scene must end as "stability".
name: stability
dt: 0.001
duration: 1.0
floor: {enabled: true, height: 0.0}
materials:
  ball: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.2, break_ratio: 1.3}
bodies:
  - name: ball
    material: ball
    spacing: 0.01
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0.045]
    velocity: [0, 0, -0.6]
