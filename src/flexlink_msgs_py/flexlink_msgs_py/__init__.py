"""flexlink_msgs_py: the interface of the flexlink suite (names, QoS, conversions).

Topic names, QoS profiles and message conversions arrive with the ROS-loop issue.
"""

__all__: list[str] = []
