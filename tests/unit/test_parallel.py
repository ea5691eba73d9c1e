"""The instances sharded over devices (theory 16.1): equal to one device, checked arguments.

The devices are two host (CPU) devices made by ``XLA_FLAGS`` in a subprocess: the flag must
be set before jax starts, and this test process has started it with one device."""

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import pytest

from fduvlm.cases import plunging_wing_case
from fduvlm.core import parallel
from fduvlm.errors import FduvlmInputError

SCRIPT = textwrap.dedent("""
    import dataclasses, json
    import jax, jax.numpy as jnp
    import fduvlm
    from fduvlm.cases import plunging_wing_case
    from fduvlm.core.freewake import solve_case_free
    from fduvlm.core.uvlm import solve_case

    def rel(a, b):  # largest difference over the largest value, all leaves together
        la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
        scale = max(float(jnp.max(jnp.abs(x))) for x in la)
        return max(float(jnp.max(jnp.abs(x - y))) for x, y in zip(la, lb)) / scale

    out = {"devices": jax.device_count()}
    # N = 2: M = 5 instances on 2 devices, so the padded shard is exercised too
    wing = plunging_wing_case(nc=2, ns=4, harmonics=2, rows=12, amplitude=0.25, alpha=0.08)
    solve = jax.jit(lambda c: solve_case(c).gamma)
    grad = jax.jit(jax.grad(lambda c: solve_case(c).mean["CD"]))
    free = jax.jit(lambda c: solve_case_free(c, tol=1e-11)[0].wake_nodes)
    for k, fn in {"solve": solve, "grad": grad, "free": free}.items():
        one = fn(dataclasses.replace(wing, devices=1))
        two = fn(dataclasses.replace(wing, devices=2))
        leaf = jax.tree_util.tree_leaves(two)[0]
        out[k] = {"rel": rel(one, two), "used": len(leaf.sharding.device_set),
                  "used_one": len(jax.tree_util.tree_leaves(one)[0].sharding.device_set)}
    auto = solve(wing)  # devices=None: automatic
    out["auto_used"] = len(auto.sharding.device_set)
    out["auto_rel"] = rel(solve(dataclasses.replace(wing, devices=2)), auto)
    print("RESULT " + json.dumps(out))
""")


@pytest.mark.slow
def test_two_devices_give_the_one_device_answer():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
               JAX_PLATFORMS="cpu")
    p = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                       text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
    out = json.loads(line[7:])
    assert out["devices"] == 2
    for key in ("solve", "grad", "free"):
        r = out[key]
        assert r["rel"] <= 1e-12, (key, r)  # sharded = one device (16.1)
        assert r["used"] == 2 and r["used_one"] == 1, (key, r)  # really on two devices
    assert out["auto_used"] == 2 and out["auto_rel"] <= 1e-12  # None takes both devices


def test_shard_count_takes_the_fewest_devices_for_the_fewest_instances(monkeypatch):
    monkeypatch.setattr(parallel, "available", lambda: 4)
    assert parallel.shard_count(None, 5) == 3  # 2 + 2 + 1 (one padded slot), not 4 devices
    assert parallel.shard_count(None, 1) == 1
    assert parallel.shard_count(None, 9) == 3  # 3 each
    assert parallel.shard_count(None, 11) == 4
    assert parallel.shard_count(2, 5) == 2
    assert parallel.shard_count(4, 3) == 3  # never more devices than instances


@pytest.mark.parametrize("bad", [0, 2, 1.5, "2", True])
def test_devices_are_checked(bad):
    case = plunging_wing_case(nc=1, ns=2, harmonics=1)
    with pytest.raises(FduvlmInputError, match="solver.devices"):
        dataclasses.replace(case, devices=bad).validate()
