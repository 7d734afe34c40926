# The demo scene (scripts/demo.sh, docs/haptics.md): a firm, brittle block clamped to the table by
# its bottom layer, and the haptic tool 3 mm above it. Pressed a few millimetres it dents, cracks
# and breaks, and the force the device renders drops when it does (peak 1.66 N, 83 % less within
# 20 ms, docs/haptics.md, "The demo").
name: demo
contact:
  # The tool touches the block with the capsule it was carved from (the surface contact, the
  # default): a flat face feels flat and a firm press holds to the device's clamp
  # (docs/haptics.md, "Surface contact"). tool_stiffness is its pressure stiffness per mass of a
  # flat layer.
  tool_stiffness: 2000
dt: 0.001
duration: 10.0
floor: {enabled: true, height: 0.0}
materials:
  # k1 400 N/m: the capsule spreads the load over the face, and the block of k1 800 dented and
  # yielded at 2.6 N but broke only 3 springs below the Touch's 3.3 N clamp (docs/haptics.md).
  # Friction (mu_s 0.5, mu_d 0.4): the tool stays where it presses instead of skidding on the face.
  brittle: {mass: 1.0e-3, k1: 400, k2: 8, gamma: 0.1, yield_ratio: 1.01, break_ratio: 1.02,
            friction_static: 0.5, friction_dynamic: 0.4}
  # The tool: stiff enough not to bend at the device's 3.3 N, light enough (0.3 g a mass, about
  # 9 g in all) that moving it in free space is hardly felt: 0.030 N RMS at 0.3 m/s, where a
  # 1 g-a-mass stylus gave 0.094 N (docs/haptics.md, "Free-space drag").
  stylus: {mass: 3.0e-4, k1: 3000, k2: 300, gamma: 0.1, yield_ratio: 1.5, break_ratio: 2.0}
bodies:
  - name: block
    material: brittle
    spacing: 0.01
    shape: {box: {masses: [6, 6, 4]}}
    position: [0, 0, 0.0081650]
    drive: {hold: handle, handle_fraction: 0.25}
  - name: tool
    material: stylus
    spacing: 0.01
    shape: {capsule: {radius: 0.01, length: 0.04}}
    position: [0.0021, -0.0013, 0.062]
    tool: {handle_fraction: 0.3, stiffness: 300, damping: 1.0}
