"""A suite: the experiment format, the node registry, the wiring and launch of a run, the
access policy, the generated parameter docs."""
