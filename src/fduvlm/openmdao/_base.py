"""What every fduvlm component shares: the case (static), the design parameters (inputs
with units) and the sizes of a case. Thin: no physics here."""

from __future__ import annotations

import jax
import openmdao.api as om

from .. import parameters as _params
from ..core import harmonic
from ..core.case import Case
from ..core.topology import case_topology


def sizes(case):
    """Static sizes: M instances, P rings, Nn ring nodes, Nw wake nodes, nte, nw."""
    top = case_topology(case)
    nn = sum((nc + 1) * (ns + 1) for nc, ns in top.shapes)
    nwn = sum((top.nw + 1) * (ns + 1) for _, ns in top.shapes)
    return dict(M=case.n_instances, P=top.n_rings, Nn=nn, Nw=nwn, nte=top.nte, nw=top.nw)


def shaped(case):
    """Whether the case's wake has free control points (then ``wake_cp`` is an input)."""
    return case.wake_shape is not None and case.wake_shape.n_free() > 0


class CaseStage:
    """Mixin of the fduvlm components. Options: ``case`` (a :class:`fduvlm.Case`, fixed
    after setup) and ``parameters`` (a tuple of :class:`fduvlm.parameters.Parameter`, each
    an input of this component, shared by name across the group).

    The stages are plain ``om.ExplicitComponent`` / ``om.ImplicitComponent`` subclasses that
    implement only OpenMDAO's public hooks (``setup``, ``compute``,
    ``compute_jacvec_product``; ``apply_nonlinear``, ``solve_nonlinear``, ``linearize``,
    ``solve_linear``, ``apply_linear``); the physics is the pure-JAX ``primal`` of
    each stage, jitted here with its jvp and vjp. ``om.JaxExplicitComponent`` would need
    its private methods overridden (it assigns its own, un-jitted products in
    ``_setup_partials``), so it is not used (tests/openmdao/test_public_hooks.py)."""

    def initialize(self):
        self.options.declare("case", types=Case, recordable=False,
                             desc="the fduvlm Case (static)")
        self.options.declare("parameters", default=(), types=(tuple, list), recordable=False,
                             desc="design parameters (fduvlm.parameters.Parameter)")

    # --- jitted primal and products ----------------------------------------------------
    # primal takes (*stage inputs, *parameters) positionally, in add order, and
    # returns the outputs positionally in add_output order. (OpenMDAO 3.45's JAX components
    # evaluate compute_primal eagerly and re-derive the vjp un-jitted whenever the inputs
    # change: ~1 s per run on the smallest case.) Here the primal, its jvp and its
    # linearisation are each jitted once per component, and the linearisation (a jax.vjp
    # closure: a pytree of residual arrays) is kept until the inputs change. Once
    # reverse-mode products have been asked for, the primal evaluation itself returns the
    # linearisation (one forward pass serves both).
    def _jax_fns(self):
        fns = getattr(self, "_fduvlm_fns", None)
        if fns is None:
            def f(*a):
                out = self.primal(*a)
                return tuple(out) if isinstance(out, tuple | list) else (out,)

            fns = dict(
                primal=jax.jit(f),
                primal_lin=jax.jit(lambda *a: jax.vjp(f, *a)),
                jvp=jax.jit(lambda x, dx: jax.jvp(f, x, dx)[1]),
                lin=jax.jit(lambda x: jax.vjp(f, *x)[1]),
                apply=jax.jit(lambda fn, ct: fn(ct)),
            )
            self._fduvlm_fns = fns
            self._fduvlm_lin = (None, None)
            self._fduvlm_rev = False
        return fns

    def _evaluate(self, inputs):
        """Primal outputs of ``inputs``; keeps the linearisation (keyed by the inputs' hash)
        once reverse mode is in use."""
        fns = self._jax_fns()
        x = tuple(inputs.values())
        if not self._fduvlm_rev:
            return fns["primal"](*x)
        out, lin = fns["primal_lin"](*x)
        self._fduvlm_lin = (inputs.get_hash(), lin)
        return out

    def _products(self, key, x, mode, tangents=None, cotangents=None):
        fns = self._jax_fns()
        if mode == "fwd":
            return fns["jvp"](x, tangents)
        self._fduvlm_rev = True
        if self._fduvlm_lin[0] != key:
            self._fduvlm_lin = (key, fns["lin"](x))
        return fns["apply"](self._fduvlm_lin[1], cotangents)

    @property
    def case(self):
        return self.options["case"]

    @property
    def n_params(self):
        return len(self.options["parameters"])

    def add_parameter_inputs(self):
        case = self.case
        params = tuple(self.options["parameters"])
        for p, v0 in zip(params, _params.check(case, params), strict=True):
            self.add_input(p.name, val=v0 if p.shape else v0.reshape(1),
                           shape=p.shape or (1,), units=p.units,
                           desc=f"design parameter: {p.path}")

    def case_with(self, values, wake_cp=None):
        """The case with the parameter inputs ``values`` (and the free wake control points
        ``wake_cp``, if given) set (traced)."""
        case = _params.apply(self.case, tuple(self.options["parameters"]), values)
        if wake_cp is not None:
            case = case.replace(wake_shape=case.wake_shape.with_free_vector(wake_cp))
        return case

    def times(self, case):
        return harmonic.instance_times(case.harmonics, case.omega)


class ExplicitStage(CaseStage, om.ExplicitComponent):
    """Explicit fduvlm stage: jitted compute and matrix-free products (OpenMDAO treats a
    component that defines ``compute_jacvec_product`` as matrix-free)."""

    def compute(self, inputs, outputs, discrete_inputs=None, discrete_outputs=None):
        """The stage's outputs: its jitted ``primal``."""
        outputs.set_vals(self._evaluate(inputs))

    def compute_jacvec_product(self, inputs, d_inputs, d_outputs, mode, discrete_inputs=None):
        """The jitted jvp (fwd) or vjp (rev, the linearisation kept per input point)."""
        x = tuple(inputs.values())
        if mode == "fwd":
            d_outputs.set_vals(self._products(None, x, mode, tangents=tuple(d_inputs.values())))
        else:
            d_inputs.set_vals(self._products(inputs.get_hash(), x, mode,
                                             cotangents=tuple(d_outputs.values())))


def split(args, n_params):
    """``(stage inputs, parameter values)`` from a flat argument tuple."""
    if n_params == 0:
        return tuple(args), ()
    return tuple(args[:-n_params]), tuple(args[-n_params:])
