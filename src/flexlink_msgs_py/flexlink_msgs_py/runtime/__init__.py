"""What every node and launcher runs on: the node runner, deadlines, lockstep gating, clock
jumps, overload verdicts, domains and namespaces."""
