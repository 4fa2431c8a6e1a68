"""The estimator node: its parameters, its view of the measurement stream and the ROS glue."""
