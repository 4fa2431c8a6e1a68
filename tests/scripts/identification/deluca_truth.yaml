# The "true" arm of the identification test (tests/scripts/test_identify.py): the deluca
# preset with EI +15 %, the modal damping ratio ×2, the payload mass −20 % and the hub-1
# inertia +10 %, as issue 36 sets them. The fit starts from the nominal deluca.
/**:
  ros__parameters:
    robot:
      name: deluca_truth
      description: "deluca, perturbed: EI x1.15, zeta x2, payload x0.8, hub 1 inertia x1.1"
      model: assumed_modes
      mode_shapes: clamped_mass
      link_length: [0.5, 0.5]
      link_density: [0.2, 0.2]
      link_flexural_rigidity: [1.15, 1.15]
      modes_per_link: [2, 2]
      modal_damping_ratio: [0.02, 0.02]
      hub_inertia: [0.11, 0.1]
      hub_mass: [0.0, 1.0]
      payload_mass: 0.08
      payload_inertia: 0.0005
      gravity: 0.0
      geometric_stiffness: false
