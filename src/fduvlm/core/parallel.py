"""The time instances sharded over devices (theory sec. 16).

The M = 2N+1 instances are independent in everything that costs: the Biot-Savart sums that
build the influence matrices (eq. 7.1-7.2), the induced velocities of the loads (eq. 8.1)
and of the free wake (eq. 14.1), and the LU factorisations and triangular solves of the
``A_i`` (eq. 7.4-7.6). Only the trailing-edge Schur system (a few ``(M nte)^2`` numbers)
couples them. :func:`map_instances` therefore runs a per-instance loop as ``shard_map`` over
a one-axis device mesh: each device takes ``ceil(M/D)`` instances (the last shard padded with
copies of instance 0, cut from the result), slices them from its replicated input, runs them
in its own loop, and the results are all-gathered, so every device holds all of them and the
small coupled remainder runs replicated. With one device it is the plain ``lax.map``:
nothing changes. Each instance sees the same arithmetic on any number of devices.
"""

from __future__ import annotations

from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

from ..errors import FduvlmInputError

AXIS = "instances"


def available() -> int:
    """Devices this process can shard over (``jax.devices()``: all hosts' under
    ``jax.distributed.initialize``)."""
    return jax.device_count()


def check_devices(devices) -> None:
    """``devices`` is None (automatic) or a whole number from 1 to the devices available."""
    n = available()
    if devices is None:
        return
    if isinstance(devices, bool) or not isinstance(devices, (int, np.integer)):
        raise FduvlmInputError("solver.devices", devices,
                               f"a whole number of devices from 1 to {n}, or None (all)")
    if not 1 <= int(devices) <= n:
        raise FduvlmInputError(
            "solver.devices", devices,
            f"from 1 to {n}: the devices jax sees here ({jax.default_backend()}); on a CPU "
            "set XLA_FLAGS=--xla_force_host_platform_device_count=K before jax is imported")


def shard_count(devices, M: int) -> int:
    """Devices the M instances are spread over. None (automatic): every device, but no
    more than the fewest that still gives each the same ``ceil(M / available)`` instances
    (M = 5 on 4 devices: 3 devices of 2, not 4 with three idle padded slots)."""
    n = available() if devices is None else int(devices)
    n = max(1, min(n, M))
    per = -(-M // n)
    return -(-M // per)


@lru_cache(maxsize=8)
def mesh(D: int) -> Mesh:
    """The one-axis mesh of the first D devices."""
    return Mesh(np.array(jax.devices()[:D]), (AXIS,))


def map_instances(fn, args, devices=None):
    """``lax.map(fn, args)`` over the leading (instance) axis of every leaf of ``args``,
    sharded over :func:`shard_count` devices (see the module text)."""
    M = jax.tree_util.tree_leaves(args)[0].shape[0]
    D = shard_count(devices, M)
    if D == 1:
        return jax.lax.map(fn, args)
    pad = -(-M // D) * D - M

    def padded(x):
        if not pad:
            return x
        return jnp.concatenate([x, jnp.broadcast_to(x[:1], (pad,) + x.shape[1:])], 0)

    per = (M + pad) // D

    def local(a):  # this device's instances (sliced here: the inputs stay replicated, so
        # the partitioner moves nothing in), then every device's, gathered: replicated
        i = jax.lax.axis_index(AXIS)
        mine = jax.tree_util.tree_map(
            lambda x: jax.lax.dynamic_slice_in_dim(x, i * per, per, 0), a)
        return jax.tree_util.tree_map(lambda y: jax.lax.all_gather(y, AXIS, tiled=True),
                                      jax.lax.map(fn, mine))

    # check_vma off: the gathered value is the same on every device, which the check cannot
    # infer from all_gather (jax 0.10)
    out = jax.shard_map(local, mesh=mesh(D), in_specs=(PartitionSpec(),),
                        out_specs=PartitionSpec(), check_vma=False)(
        jax.tree_util.tree_map(padded, args))
    return jax.tree_util.tree_map(lambda y: y[:M], out)
