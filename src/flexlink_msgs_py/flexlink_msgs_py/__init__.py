"""flexlink_msgs_py: the interface of the flexlink suite, and what its nodes run on.

At the top, the contract: topic names (:mod:`.topics`), joint/mode/gauge names
(:mod:`.names`), QoS profiles (:mod:`.qos`), node topologies (:mod:`.topology`), the
error hierarchy (:mod:`.errors`). Below: :mod:`.codec` (messages on the wire),
:mod:`.parameters` (a node's parameter table), :mod:`.bag` (recording and reading
rosbag2) and :mod:`.runtime` (the node runner, deadlines, lockstep gating). Importing
the package imports nothing else.
"""

__all__: list[str] = []
