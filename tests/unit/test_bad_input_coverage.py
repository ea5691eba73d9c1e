"""Every argument of every public constructor and every case-file key has a bad-input row
(issue 16). The rows here are generated from the constructors' own fields and the case-file
reader's own key tables, so a field or key added without a check fails this module: a value
of the wrong kind must be refused with a :class:`FduvlmInputError` that names the argument and
shows the value. The hand-written rows of ``test_errors.py`` cover ranges, units and
consistency; these cover every name."""

import dataclasses

import numpy as np
import pytest

import fduvlm as f
from fduvlm.api import check_case
from fduvlm.cases import casefile, parse_case, rotor_case
from fduvlm.errors import FduvlmInputError

from .test_errors import _mesh_case, toml_case, wing_case

BAD = "bad"  # not a number, vector, motion, geometry or any allowed choice


def _moving(motion):
    return wing_case(motion=motion, harmonics=1, dt=0.5, omega=1.0)


def _rotor():
    return rotor_case(nc=1, ns=2, advance_ratio=0.2, harmonics=1, inflow="freestream")


def _with_surface(case, **kw):
    s = case.surfaces[0]
    return case.replace(surfaces=(dataclasses.replace(s, **kw),) + case.surfaces[1:])


def _mesh():
    return _mesh_case(np.asarray(f.Wing(span=4.0, nc=2, ns=4).nodes()))


# each public constructor: a valid case holding it, the object in that case, and how a
# replaced object goes back into a case
def _geometry(case):
    return (case, case.surfaces[0].geometry, lambda g: _with_surface(case, geometry=g))


def _motion(case):
    return (case, case.surfaces[0].motion, lambda m: _with_surface(case, motion=m))


def _field(case, name):
    return (case, getattr(case, name), lambda v: dataclasses.replace(case, **{name: v}))


def _sampled():
    X = np.asarray(f.Wing(span=4.0, nc=2, ns=4).nodes())
    z = 0.1 * np.sin(2 * np.pi * np.arange(3) / 3)
    return _motion(_moving(f.Sampled(X[None] + z[:, None, None, None] * np.array([0, 0, 1.0]),
                                     1)))


HOSTS = {
    "Wing": lambda: _geometry(wing_case()),
    "RotorBlade": lambda: _geometry(_rotor()),
    "MeshGeometry": lambda: _geometry(_mesh()),
    "Surface": lambda: (wing_case(), wing_case().surfaces[0],
                        lambda s: wing_case().replace(surfaces=(s,))),
    "Flow": lambda: _field(wing_case(), "flow"),
    "Reference": lambda: _field(wing_case(), "reference"),
    "RotorReference": lambda: _field(_rotor(), "rotor"),
    "Plunge": lambda: _motion(_moving(f.Plunge(0.1))),
    "Pitch": lambda: _motion(_moving(f.Pitch(0.1))),
    "Rotation": lambda: _motion(_rotor()),
    "Compose": lambda: _motion(_moving(f.Compose((f.Plunge(0.1), f.Pitch(0.05))))),
    "UserMotion": lambda: _motion(_moving(f.UserMotion(lambda X0, t, w: X0))),
    "Sampled": _sampled,
    "WakeShape": lambda: _field(wing_case(wake_shape=f.WakeShape.prescribed(ncp=4)),
                                "wake_shape"),
}

# what a field of the wrong kind is, where "bad" is a valid value (a free-form name)
BAD_VALUE = {"name": 3}
# fields that are not inputs: derived from the others and documented as such
NOT_INPUTS = {
    "Case.wake_model": "the inflow model Case resolves from `inflow` (an output of __post_init__)",
}


def _constructor_rows():
    rows = []
    for cls_name in HOSTS:
        cls = getattr(f, cls_name)
        for fld in dataclasses.fields(cls):
            rows.append((cls_name, fld.name))
    rows += [("Case", fld.name) for fld in dataclasses.fields(f.Case)
             if f"Case.{fld.name}" not in NOT_INPUTS]
    return rows


def _build_bad(cls_name, name):
    value = BAD_VALUE.get(name, BAD)
    if cls_name == "Case":
        return dataclasses.replace(wing_case(), **{name: value})
    _, obj, put = HOSTS[cls_name]()
    return put(dataclasses.replace(obj, **{name: value}))


def test_every_public_constructor_is_covered():
    """A public dataclass that takes user input and has no host above fails here."""
    skip = {"Case", "Steady", "Solution", "Results"}  # Steady has no fields
    for n in f.__all__:
        o = getattr(f, n)
        if isinstance(o, type) and dataclasses.is_dataclass(o) and n not in skip:
            assert n in HOSTS or n in NOT_IN_A_CASE, f"{n}: add a host for its bad-input rows"


# public constructors that are not part of a case, with the check that refuses them
NOT_IN_A_CASE = {"Parameter": "fduvlm.parameters.check (OpenMDAO and casadi adapters)"}


@pytest.mark.parametrize("name", [fl.name for fl in dataclasses.fields(f.Parameter)])
def test_parameter_argument_of_the_wrong_kind_is_refused(name):
    from fduvlm import parameters

    value = BAD_VALUE.get(name, BAD)
    bad = dataclasses.replace(parameters.twist(), **{name: value})
    with pytest.raises(FduvlmInputError) as e:
        parameters.check(wing_case(), (bad,))
    msg = str(e.value)
    assert f"Parameter.{name}" in msg and repr(value) in msg, msg


@pytest.mark.parametrize("cls_name,name", _constructor_rows(),
                         ids=[f"{c}.{n}" for c, n in _constructor_rows()])
def test_constructor_argument_of_the_wrong_kind_is_refused(cls_name, name):
    value = BAD_VALUE.get(name, BAD)
    with pytest.raises(FduvlmInputError) as e:
        check_case(_build_bad(cls_name, name))
    msg = str(e.value)
    assert "invalid" in msg and repr(value) in msg, msg
    # named in the caller's terms: the Python argument itself, not only its case-file key
    assert f"{cls_name}.{name}" in msg, msg


# ---- case-file keys: every key of the reader's tables -------------------------------------

def _motion_doc(kind):
    base = {"plunge": {"amplitude": 0.1, "omega": 1.0},
            "pitch": {"amplitude": 0.1, "omega": 1.0},
            "plunge_pitch": {"plunge_amplitude": 0.1, "pitch_amplitude": 0.05, "omega": 1.0},
            "none": {}, "rotor": {"omega": 20.0}}[kind]
    return {"kind": kind, **base}


def _rotor_doc(**over):
    d = {"name": "r", "flow": {"velocity": [0.0, 0.0, -1.0]},
         "surface": {"kind": "rotor", "radius": 1.0, "chord": 0.1, "panels_chordwise": 1,
                     "panels_spanwise": 2},
         "motion": {"kind": "rotor", "omega": 20.0}}
    d.update(over)
    return d


def _toml_rows():
    """(where, key, document with the bad value) for every key of every reader table."""
    rows = []
    for k in sorted(casefile.TOP_KEYS):
        d = toml_case()
        if k == "surfaces":
            d.pop("surface")
        d[k] = 3 if k == "name" else BAD
        rows.append(("", k, d))
    for k in sorted(casefile.FLOW_KEYS):
        rows.append(("flow", k, toml_case(**{f"flow__{k}": BAD})))
    for k in sorted(casefile.WING_KEYS):
        rows.append(("surface", k, toml_case(**{f"surface__{k}": BAD_VALUE.get(k, BAD)})))
    for k in sorted(casefile.ROTOR_KEYS):
        d = _rotor_doc()
        d["surface"][k] = BAD_VALUE.get(k, BAD)
        rows.append(("surface", k, d))
    for kind, keys in sorted(casefile.MOTION_KEYS.items()):
        for k in sorted(keys):
            m = _motion_doc(kind)
            m[k] = BAD
            d = _rotor_doc(motion=m) if kind == "rotor" else toml_case(motion=m)
            rows.append(("motion", k, d))
    for k in sorted(casefile.SOLVER_KEYS):
        extra = {"method": "time-marching"} if k in ("periods", "ramp_periods") else {}
        rows.append(("solver", k, toml_case(solver={**extra, k: BAD},
                                            motion=_motion_doc("plunge"))))
    for k in sorted(casefile.REFERENCE_KEYS):
        rows.append(("reference", k, toml_case(reference={k: BAD})))
    for k in sorted(casefile.WAKE_KEYS):
        w = {k: BAD}
        if k in casefile.FORCE_FREE_KEYS and k != "max_iterations":
            w["model"] = "force-free"
        elif k in casefile.FREE_KEYS and k != "far_rows":
            w["model"] = "free"
        if k == "regularization":
            w[k] = {"Dz": BAD}
        d = _rotor_doc(wake=w) if k in ("far_rows", "inflow", "far_step") else toml_case(
            wake=w, motion=_motion_doc("plunge"))
        rows.append(("wake", k, d))
    return rows


@pytest.mark.parametrize("where,key,doc", _toml_rows(),
                         ids=[f"{w}.{k}" if w else k for w, k, _ in _toml_rows()])
def test_case_file_key_of_the_wrong_kind_is_refused(where, key, doc):
    with pytest.raises(FduvlmInputError) as e:
        parse_case(doc)
    msg = str(e.value)
    assert "invalid" in msg and (f"{where}.{key}" if where else key) in msg, msg
