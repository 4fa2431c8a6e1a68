# The seed chapter's case study, Eq. (5.86), as published.
#
# M is constant and NOT positive definite (two negative eigenvalues): it cannot be the
# inertia of a physical arm. The preset reproduces the book as published and the
# loader warns about it. F = G = 0 (no Coriolis, no gravity), as in the book.
# Erratum: (5.86) prints M22 as a 2x2 identity; M22 is 4x4 (2 links x 2 modes), so
# I_4 is used.
# Strain and kinematics use clamped-free mode shapes on the 0.45 m links.
/**:
  ros__parameters:
    robot:
      name: book
      description: "Seed chapter case study (5.86): constant M, D, K as published"
      model: constant_inertia
      mode_shapes: clamped_free
      link_length: [0.45, 0.45]           # m
      modes_per_link: [2, 2]
      # q = [theta1, theta2, v11, v12, v21, v22]; row-major 6x6
      inertia_matrix: [1.0, 2.0, 1.0, 1.0, 0.2, 0.3,
                       2.0, 1.0, 0.5, 0.1, 2.0, 0.7,
                       1.0, 0.5, 1.0, 0.0, 0.0, 0.0,
                       1.0, 0.1, 0.0, 1.0, 0.0, 0.0,
                       0.2, 2.0, 0.0, 0.0, 1.0, 0.0,
                       0.3, 0.7, 0.0, 0.0, 0.0, 1.0]
      damping_matrix_diagonal: [0.04, 0.08, 0.03, 0.06]
      stiffness_matrix_diagonal: [0.02, 0.04, 0.03, 0.06]
