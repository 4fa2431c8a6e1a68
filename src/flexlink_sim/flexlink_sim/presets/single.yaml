# One flexible link on a hub (n = 1): the common rotary flexible-link teaching rig,
# a 20.8 x 0.81 mm steel strip, 0.419 m long, no payload. Its EI, 0.186 N m^2, is the
# strip's (E = 202 GPa). Its density is not: 0.155 kg/m is 65 g over 0.419 m, while the
# bare strip is 0.132 kg/m (7850 kg/m^3), so 17 % of the preset's link mass is not the
# strip's. The value is kept, so that every figure of single here stays what it was;
# fit your rig's EI and damping from a bag (docs/identify.md).
# Geometric stiffness on: a real strip stiffens as it spins (centrifugal tension); the
# linear-deformation model softens instead (docs/model_validity.md). No published model
# is reproduced here, so the preset takes the better physics.
/**:
  ros__parameters:
    robot:
      name: single
      description: "Rotary flexible link: 0.419 m steel strip on a hub"
      model: assumed_modes
      mode_shapes: clamped_free
      link_length: [0.419]                # m
      link_density: [0.155]               # kg/m
      link_flexural_rigidity: [0.186]     # N m^2
      modes_per_link: [2]
      modal_damping_ratio: [0.01]
      hub_inertia: [0.00208]              # kg m^2
      hub_mass: [0.0]
      payload_mass: 0.0
      payload_inertia: 0.0
      gravity: 0.0
      geometric_stiffness: true           # centrifugal stiffening (flexlink_sim.model.dynamics)
