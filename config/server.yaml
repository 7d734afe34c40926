# kudaku-server's configuration (docs/server.md, "Configuration"). Every key is optional; the
# values below are the defaults. Command-line options override them (--scene, --period,
# --device, --domain, --dds-config, --priority, --cpu, --mlock, --log-level), and so does
# --set PATH=VALUE for any key, e.g. --set safety.watchdog_timeout=0.02.
scene: scenes/poke.yaml        # relative to this file's directory
period: 0.001                  # [s] tick period; simulated time is tick x the scene's dt
state_every: 10                # BodyState every N ticks (100 Hz); 1: every tick
snapshot_every: 10             # [s] of simulated time: a WorldSnapshot (the exact state, for
                               # verifying from mid-session) this often; 0: only on request
profile_every: 100             # SimProfile window [ticks] (10 Hz)
log_level: info                # trace, debug, info, warn, error
device:
  profile: touch               # touch, omni (3.3 N), falcon (8 N), omega (12 N), none (0 N)
  # Any of these overrides the profile's value:
  # max_force: 3.3             # [N]
  # max_torque: 0              # [N m]
  # stiffness: 300             # [N/m] coupling stiffness, applied to every tool of the scene
  # damping: 1.0               # [N s/m] coupling damping
  # max_force_rate: 1000       # [N/s]
  # max_tool_speed: 2.0        # [m/s] faster commanded motion is a jump
  # max_tool_angular_speed: 20 # [rad/s] the same for turning
safety:                        # docs/safety.md
  watchdog_timeout: 0.010      # [s] no valid command for this long: ramp the force to zero
  watchdog_ramp: 0.010         # [s] duration of that ramp (and of the ramp down of a pause or
                               # a scene swap); silent for timeout + ramp: the tool is free again
  quaternion_tolerance: 0.001  # |norm - 1| up to this is normalised, above it rejected
  speed_policy: reanchor       # a jump (faster than max_tool_speed / _angular_speed): reanchor
                               # (the force restarts from zero), or reject
  workspace: {min: [-0.5, -0.5, -0.1], max: [0.5, 0.5, 0.8]}  # [m] world frame
  engage_ramp: 0.25            # [s] after a transition, the force ramps in over this once the
                               # tool is at the device's pose
  anchor_speed: 0.1            # [m/s] a re-anchored tool approaches the device at most this fast
  anchor_angular_speed: 1.0    # [rad/s] ... and turns toward it at most this fast
  anchor_settle: 0.05          # [s] time constant of the approach's last part
scenes:                        # what LOAD_SCENE may load (docs/safety.md, "The control plane")
  dir: scenes                  # the allowlisted directory (relative to this file)
  max_file_bytes: 1048576      # a larger scene file is refused
  max_masses: 200000           # a scene with more masses is refused before it is built
  step_budget: 0.8             # of the period: a scene whose estimated step is longer is refused
  step_cost_per_mass: 0        # [us] for that estimate; 0: measured at start
control:
  max_clients: 64              # client records kept for duplicate detection (least recent go)
  max_requests_per_tick: 4     # control requests handled per period; the rest wait
dds:
  domain: 0
  config: cyclonedds.xml       # relative to this file; "" to use CYCLONEDDS_URI
  max_tools: 8
  command_deadline: 0.020      # [s] deadline QoS requested on ToolCommand (clients offer 20 ms)
  feedback_deadline: 0.005     # [s] deadline QoS offered on ToolFeedback (clients request 5 ms)
rt:
  priority: 0                  # SCHED_FIFO 1..99 for the tick thread; 0: SCHED_OTHER
  cpu: -1                      # pin the tick thread to a CPU; -1: no
  mlock: false                 # mlockall at start (warns when not permitted)
  step_threads: 1              # 1..8 threads step the world (bit-identical for any value); the
                               # extra ones only for scenes of >= 1000 masses
