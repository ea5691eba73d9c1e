"""Regression: the built-in cases reproduce their stored Fourier coefficients."""

import json
from pathlib import Path

import numpy as np
import pytest

from fduvlm.api import solve
from fduvlm.cases import BUILTIN, builtin_case_path, load_case

REF = json.loads((Path(__file__).parent / "data" / "builtin.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_builtin_case_regression(name):
    case, meta = load_case(builtin_case_path(name))
    r = solve(case, meta["name"])
    ref = REF[name]
    # the built-in wake is long enough for its case: its truncation is not flagged (6.2b)
    assert r.extra["wake"]["truncation_estimate"] < 0.01, r.extra["wake"]
    assert not any("wake ends" in n for n in r.extra.get("warnings", []))
    # nor is its kinematic incidence (7.1a)
    assert r.extra["kinematic_incidence_deg"] < 50.0
    assert not any("meets a panel" in n for n in r.extra.get("warnings", []))
    # nor is any of its lattice in reverse flow (7.1b)
    assert r.extra["reverse_flow"]["area_fraction"] == 0.0
    # coefficients that vanish by symmetry are round-off (~1e-12); compare them against the
    # case's largest coefficient
    scale = max(np.abs(np.asarray(v)).max() for v in ref["fourier"].values())
    for k, v in ref["fourier"].items():
        v = np.asarray(v)
        np.testing.assert_allclose(r.fourier[k], v, rtol=1e-7, atol=1e-9 * scale, err_msg=k)
    g = np.asarray(ref["gamma_te"])
    np.testing.assert_allclose(r.gamma_te[0], g, rtol=1e-7, atol=1e-10 * np.abs(g).max())
