"""flexlink_estimation: discretisation and Kalman filters (pure) and the estimator node.

The filters arrive with the estimator issue; the package exists so the workspace layout
of DESIGN.md is complete and installable.
"""

__all__: list[str] = []
