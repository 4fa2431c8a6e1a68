"""The simulator node: its parameters, command inputs, outputs and diagnostics (ROS glue
over flexlink_sim.simulation)."""
