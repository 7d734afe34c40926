# The drop test of the paper (Fig. 4): a sphere of radius 0.04 m (381 masses at L = 0.01 m), every
# mass moving at 0.6 m/s toward a perfectly elastic floor, no gravity. Vary the outcome with
#   kudaku-sim config/scenes/drop.yaml --set materials.ball.yield_ratio=1.05 --set materials.ball.break_ratio=1.08
# The damping is the shipped 0.01 N s/m (docs/model.md, "Damping": the paper's 10 read as N ms/m).
name: drop
dt: 0.001
duration: 1.0
floor: {enabled: true, height: 0.0}
materials:
  ball: {mass: 1.0e-4, k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.01, break_ratio: 1.05}
bodies:
  - name: ball
    material: ball
    spacing: 0.01
    shape: {sphere: {radius: 0.04}}
    position: [0, 0, 0.045]      # lowest mass 5 mm above the floor
    velocity: [0, 0, -0.6]
