"""flexlink_msgs_py: the interface of the flexlink suite.

Topic names (:mod:`.topics`), joint/mode/gauge names (:mod:`.names`), QoS profiles
(:mod:`.qos`), numpy ⇄ message conversions (:mod:`.convert`), node topologies
(:mod:`.topology`), parameter tables (:mod:`.param_table`) and the error hierarchy
(:mod:`.errors`), defined here and nowhere else.

Importing the package imports nothing else: the pure modules (``errors``, ``names``,
``topics``, ``topology``, ``param_table``, ``bagread``) load without rclpy, the ROS ones
(``qos``, ``convert``, ``ros_parameters``, ``runner``, the recorder node) with it.
"""

__all__: list[str] = []
