"""The OpenMDAO stages use only OpenMDAO's public hooks (issue 13): no stage defines a
method whose name OpenMDAO's component classes define with a leading underscore, every
public hook a stage defines keeps OpenMDAO's own signature, and OpenMDAO sees each stage as
matrix-free (a stage it did not would get its partials from ``compute_partials``, which no
stage has: zero derivatives, silently)."""

import inspect

import openmdao.api as om
import pytest
from openmdao.core.component import Component

import fduvlm.openmdao as fom

STAGES = [getattr(fom, n) for n in fom.__all__
          if isinstance(getattr(fom, n), type) and issubclass(getattr(fom, n), Component)]


def own_methods(cls):
    """Names defined by the classes in ``cls``'s MRO that are not OpenMDAO's (or object)."""
    return {name: obj for klass in reversed(cls.__mro__)
            if not is_openmdao(klass) for name, obj in vars(klass).items()
            if callable(obj) or isinstance(obj, property)}


def is_openmdao(klass):
    return klass is object or klass.__module__.split(".")[0] == "openmdao"


def openmdao_names(cls):
    return {name for klass in cls.__mro__ if is_openmdao(klass) for name in vars(klass)}


def private_overrides(cls):
    om_names = openmdao_names(cls)
    return sorted(n for n in own_methods(cls)
                  if n in om_names and n.startswith("_") and not n.startswith("__"))


def test_every_stage_is_listed():
    assert {c.__name__ for c in STAGES} == {
        "BoundMeshComp", "CirculationComp", "FreeWakeComp", "InfluenceComp", "LoadsComp",
        "SolveComp", "WakeGeometryComp", "WakeResidualComp"}
    for cls in STAGES:
        assert not any(k.__name__.startswith("Jax") for k in cls.__mro__), cls


@pytest.mark.parametrize("cls", STAGES, ids=lambda c: c.__name__)
def test_no_private_openmdao_method_overridden(cls):
    assert private_overrides(cls) == []
    # OpenMDAO reserves compute_primal (it checks it against the input names and JAX
    # components call it); the stages' pure-JAX function is ``primal``
    assert "compute_primal" not in own_methods(cls)
    assert callable(own_methods(cls)["primal"])


def test_the_check_sees_a_private_override():
    # the check itself fails on a planted override of one of OpenMDAO's private hooks
    class Broken(fom.LoadsComp):
        def _setup_partials(self, *a, **k):
            pass

    assert private_overrides(Broken) == ["_setup_partials"]


@pytest.mark.parametrize("cls", STAGES, ids=lambda c: c.__name__)
def test_public_hooks_keep_openmdao_signatures(cls):
    base = om.ImplicitComponent if issubclass(cls, om.ImplicitComponent) else om.ExplicitComponent
    for name, obj in own_methods(cls).items():
        theirs = getattr(base, name, None)
        if name.startswith("_") or theirs is None or not callable(obj):
            continue
        ours = list(inspect.signature(obj).parameters)
        required = [p.name for p in inspect.signature(theirs).parameters.values()
                    if p.default is inspect.Parameter.empty
                    and p.kind is not inspect.Parameter.VAR_KEYWORD]
        # every argument OpenMDAO passes (positionally, in its order) is taken in that order
        assert ours[:len(required)] == required, (name, ours, required)


def test_stages_are_matrix_free(om_wing):
    prob = om.Problem()
    prob.model.add_subsystem("uvlm", fom.UVLMGroup(case=om_wing), promotes=["*"])
    prob.setup(mode="rev")
    prob.final_setup()
    comps = [s for s in prob.model.system_iter(recurse=True, typ=Component)
             if type(s) in STAGES]
    assert len(comps) >= 4
    for c in comps:
        assert c.matrix_free is True, c.pathname
