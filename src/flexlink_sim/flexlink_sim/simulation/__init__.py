"""The simulator's pure protocols: stepping one arm, when to step in each timing mode, who
may command, what the run reports."""
