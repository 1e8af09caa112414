"""``nidaqmx`` for a ``pamsim`` subprocess: the stand-in of tests/fake_nidaqmx.py.

Put ``tests/data/fake_daq`` first on ``PYTHONPATH``. ``$PAMSIM_TEST_DAQ`` holds the
:class:`fake_nidaqmx.FakeRig` fields as JSON (the faults to inject); when
``$PAMSIM_TEST_DAQ_RECORD`` names a file, what was done to the stand-in (the last AO
writes, whether each task was closed) is written there as JSON when the process ends.
"""

import atexit
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))  # tests/, for fake_nidaqmx
import fake_nidaqmx  # noqa: E402 - after its folder is on the path

rig = fake_nidaqmx.FakeRig(**json.loads(os.environ.get("PAMSIM_TEST_DAQ", "{}")))
_module = fake_nidaqmx.make_module(rig)
constants, errors, Task = _module.constants, _module.errors, _module.Task
sys.modules[__name__ + ".constants"] = constants
sys.modules[__name__ + ".errors"] = errors


def _record() -> None:
    path = os.environ.get("PAMSIM_TEST_DAQ_RECORD")
    if path:
        Path(path).write_text(json.dumps({
            "last_writes": rig.ao_writes()[-3:], "n_writes": len(rig.writes),
            "reads": rig.reads,
            "tasks": {t.name: t.closed for t in rig.tasks}}))


atexit.register(_record)
