"""The command lines (flexlink-launch, flexlink-report, …): argument parsing over the
library; scripts/ holds one-line wrappers."""
