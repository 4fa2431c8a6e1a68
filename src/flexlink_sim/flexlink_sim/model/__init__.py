"""The robot model (pure numpy/scipy): parameters, mode shapes, kinematics, M(q) and the
dynamics, contact, modal analysis, the validity bound."""
