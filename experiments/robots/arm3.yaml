# A planar three-link lightweight arm: this project's example of a robot file that is not
# a shipped preset (its numbers are chosen, not taken from a paper). Horizontal plane, no
# gravity; links get shorter, lighter and more flexible outwards; the last link carries
# one mode, the others two (N = 3 + 5 = 8 coordinates).
#
# Use it as any preset: `-p preset:=experiments/robots/arm3.yaml`, or hand it to a node
# as a parameter file: `--ros-args --params-file experiments/robots/arm3.yaml`.
# `python -m flexlink_sim info --preset experiments/robots/arm3.yaml` prints its modes
# (0.58 to 4.7 Hz).
/**:
  ros__parameters:
    robot:
      name: arm3
      description: "Planar three-link lightweight arm (project example)"
      model: assumed_modes
      mode_shapes: clamped_mass
      link_length: [0.4, 0.35, 0.3]            # m
      link_density: [0.3, 0.25, 0.2]           # kg/m
      link_flexural_rigidity: [2.0, 1.5, 1.0]  # N m^2
      modes_per_link: [2, 2, 1]
      modal_damping_ratio: [0.01, 0.01, 0.01]
      hub_inertia: [0.1, 0.08, 0.05]           # kg m^2
      hub_mass: [0.0, 1.0, 0.8]                # kg; hub 1 is on the fixed base
      payload_mass: 0.1                        # kg
      payload_inertia: 0.0005                  # kg m^2
      gravity: 0.0                             # m/s^2 (horizontal plane)
