"""The kernel-cache warm-up that scripts/setup_env.sh runs compiles or loads every kernel."""

from __future__ import annotations

from flexlink_control.suite import warm_kernels


def test_warm_builds_every_preset_s_kernels(capsys) -> None:
    assert warm_kernels.main() == 0
    assert "every kernel compiled or loaded" in capsys.readouterr().out
