"""A small shared fixture for the OpenMDAO components: a two-blade rotor (1x3 panels per
blade, N = 1, 8 wake rows) with a tensor-product radial/axial wake shape, and design
parameters pitch, twist and omega."""

import jax.numpy as jnp
import pytest

from fduvlm import parameters as P
from fduvlm.cases import rotor_case
from fduvlm.core.wake import WakeShape

PARAMS = (P.pitch(), P.twist(), P.omega())


@pytest.fixture(scope="session")
def om_case():
    # core 5% of the chord (default 0.1%): moving one node of a straight blade's spanwise
    # line puts its neighbours' midpoints within the core, where the induced velocity varies
    # on the core's length; a 1e-6 finite-difference step must resolve that
    case = rotor_case(nc=1, ns=3, harmonics=1, rows=8, blades=2).replace(core=0.05)
    shape = WakeShape.prescribed("cylindrical", free=("Dr", "ca"), ncp=4, ncp_span=2)
    # start off the prescribed wake so that every derivative is exercised away from D = 1
    x = shape.free_vector()
    return case.replace(wake_shape=shape.with_free_vector(x + 0.02 * jnp.linspace(-1, 1, x.size)))


@pytest.fixture(scope="session")
def om_wing():
    """A small plunging wing with its amplitude and density as parameters, prescribed wake."""
    from fduvlm.cases import plunging_wing_case

    return plunging_wing_case(span=3.0, chord=1.0, amplitude=0.1, k=0.4, nc=2, ns=3,
                              harmonics=1, rows=10, dt=0.5).replace(core=0.05)
