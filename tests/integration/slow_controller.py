"""A controller process that is slower than the period for a while: the
joint PD baseline, 3 ms a command from 2 s to 4.5 s after its start, at 500 Hz.

    python tests/integration/slow_controller.py --ros-args -p preset:=deluca -p controller:=joint_pd
"""

from __future__ import annotations

import time
from typing import Any

from flexlink_control.laws.baselines import JointPD
from flexlink_control.node import spec as controller_spec
from flexlink_control.node.controller_node import ControllerNode
from flexlink_msgs_py.runtime.runner import run_node

SLOW_FROM_S, SLOW_UNTIL_S, SLOW_S = 2.0, 4.5, 0.003


class SlowPD(ControllerNode):
    controller = "joint_pd"

    def __init__(self, **kwargs: Any):
        super().__init__("slow_pd", **kwargs)
        self.t0 = time.monotonic()
        self.start()

    def make_law(self, gains: Any) -> Any:
        law, t0 = JointPD(gains), self.t0

        class Slow:
            inputs = law.inputs

            def reset(self) -> None:
                law.reset()

            def compute(self, sample: Any, reference: Any) -> Any:
                if SLOW_FROM_S <= time.monotonic() - t0 < SLOW_UNTIL_S:
                    time.sleep(SLOW_S)
                return law.compute(sample, reference)

        return Slow()


if __name__ == "__main__":
    raise SystemExit(run_node(SlowPD, "slow_pd", table=controller_spec.table("joint_pd")))
