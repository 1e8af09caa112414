"""Strict JSON documents (pamsim.cli.jsonio)."""

import json
import math

import numpy as np

from pamsim.cli.jsonio import dumps, json_safe


def test_non_finite_numbers_become_null_and_numpy_scalars_plain():
    doc = {"a": math.nan, "b": [np.float64(1.5), math.inf], "c": (np.int64(3), "x")}
    assert json_safe(doc) == {"a": None, "b": [1.5, None], "c": [3, "x"]}
    assert json.loads(dumps(doc)) == {"a": None, "b": [1.5, None], "c": [3, "x"]}
