# The "true" one-link rig of the identification test (tests/scripts/test_identify.py):
# the single preset with EI −12 % and the modal damping ratio ×1.8. The fit starts from
# the nominal single, with EI and ζ free.
/**:
  ros__parameters:
    robot:
      name: single_truth
      description: "single, perturbed: EI x0.88, zeta x1.8"
      model: assumed_modes
      mode_shapes: clamped_free
      link_length: [0.419]
      link_density: [0.155]
      link_flexural_rigidity: [0.16368]
      modes_per_link: [2]
      modal_damping_ratio: [0.018]
      hub_inertia: [0.00208]
      hub_mass: [0.0]
      payload_mass: 0.0
      payload_inertia: 0.0
      gravity: 0.0
      geometric_stiffness: true
