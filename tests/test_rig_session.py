"""pamsim.rig.session: ``pamsim rig run`` as one call (a dry run here; the fake DAQ runs
through the command line in test_rig_runner)."""

from __future__ import annotations

from pathlib import Path

import pytest

import pamsim
from pamsim.errors import ConfigError
from pamsim.rig.logger import load_log

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rig.toml"


def test_a_dry_run_returns_the_record_the_metrics_and_its_log(tmp_path):
    started = []
    log = tmp_path / "run.csv"
    res = pamsim.run_on_rig(EXAMPLE, "sine-1.0hz", "dsmc", cycles=1, log_path=log,
                            dry_run=pamsim.DryRun("linear", pacing=False),
                            on_start=started.append)
    assert started == ["dsmc on sine-1.0hz, 1 cycle(s), 200 periods of 5 ms, dry run on "
                       "LinearPlant"]
    assert len(res.record) == 200 and res.stop is None and res.timing is None
    assert res.log_path == log and len(load_log(log)["y_deg"]) == 200
    assert 0 < res.rmste_deg < res.mte_deg and res.plant is not None


def test_a_dry_run_s_options_are_checked():
    with pytest.raises(ConfigError, match="linear plant is the design model"):
        pamsim.DryRun("linear", params=pamsim.PlantParams())
    with pytest.raises(ConfigError, match="unknown dry-run plant"):
        pamsim.DryRun("rig")
    with pytest.raises(ConfigError, match="cycles must be >= 1"):
        pamsim.run_on_rig(EXAMPLE, "sine-1.0hz", cycles=0, dry_run=pamsim.DryRun())
