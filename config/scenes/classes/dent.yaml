# Drop test (Fig. 4) with (y_p, b_p) = (1.05, 1.35): springs yield where the impact concentrates
# (about 3 %), none breaks, the shape is kept. Not one of the paper's five classes: "dent"
# (docs/model.md, "Outcome classes"); it lies between crack and stability on the map.
# Checked by tests/app/test_scenes.cpp: this scene must end as "dent".
name: dent
dt: 0.001
duration: 1.0
floor: {enabled: true, height: 0.0}
materials:
  ball: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.05, break_ratio: 1.35}
bodies:
  - name: ball
    material: ball
    spacing: 0.01
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0.045]
    velocity: [0, 0, -0.6]
