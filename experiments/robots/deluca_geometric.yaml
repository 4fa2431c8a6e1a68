# The deluca preset with the geometric (centrifugal) stiffness on: for fast motion. The
# paper's linear-deformation model (the preset) softens as the arm turns: its first
# locked-joint frequency is 1 % low at 0.55 rad/s, 5 % at 1.2 rad/s, and it diverges
# beyond 4.0-4.4 rad/s (docs/model_validity.md). Everything else is the preset's.
# Use: `python -m flexlink_sim info --preset experiments/robots/deluca_geometric.yaml --spin-rate 4`.
#
# Planar two-link lightweight arm of De Luca & Siciliano, "Closed-form dynamic model of
# planar multilink lightweight robots", IEEE Trans. SMC 21(4), 1991.
# Horizontal plane (no gravity). Each link's mode shapes are those of a clamped beam
# carrying at its tip everything beyond it (next hub, next links, payload), computed at
# load time. The modal damping ratio is this project's choice (the paper has none).
/**:
  ros__parameters:
    robot:
      name: deluca_geometric
      description: "De Luca & Siciliano (1991) arm with centrifugal stiffening"
      model: assumed_modes
      mode_shapes: clamped_mass
      link_length: [0.5, 0.5]             # m
      link_density: [0.2, 0.2]            # kg/m
      link_flexural_rigidity: [1.0, 1.0]  # N m^2
      modes_per_link: [2, 2]
      modal_damping_ratio: [0.01, 0.01]
      hub_inertia: [0.1, 0.1]             # kg m^2
      hub_mass: [0.0, 1.0]                # kg; hub 1 is on the fixed base
      payload_mass: 0.1                   # kg
      payload_inertia: 0.0005             # kg m^2
      gravity: 0.0                        # m/s^2 (horizontal plane)
      geometric_stiffness: true           # centrifugal stiffening (flexlink_sim.model.dynamics)
