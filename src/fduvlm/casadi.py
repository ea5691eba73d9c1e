"""casadi adapter: the core as casadi Functions with exact derivatives from JAX
(``pip install 'fduvlm[casadi]'``; the casadi wheel ships IPOPT).

* :func:`jax_callback` wraps any JAX function ``R^n -> R^m`` as a casadi ``Callback`` with
  reverse-mode derivatives (``get_reverse``: one ``jax.vjp`` per adjoint seed) and a Jacobian
  (``get_jacobian``: ``jax.jacrev``, m reverse sweeps), so IPOPT, ``casadi.Opti`` and casadi's
  own AD all see exact derivatives.
* :func:`coefficient_function` is the solve of a case as a Function of named design
  parameters (:mod:`fduvlm.parameters`) returning chosen coefficients: period means
  (``"CT_mean"``) or values at the 2N+1 instances (``"CL"``).

Thin: the physics is :func:`fduvlm.core.uvlm.solve_case`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from . import parameters as _params
from .core.uvlm import solve_case
from .errors import FduvlmInputError


def _casadi():
    try:
        import casadi
    except ImportError:  # pragma: no cover
        raise FduvlmInputError("casadi", None,
                               "the casadi adapter needs casadi: pip install 'fduvlm[casadi]'"
                               ) from None
    return casadi


def jax_callback(fn, n_in: int, n_out: int, name: str = "fduvlm"):
    """``fn(x[n_in]) -> y[n_out]`` (JAX) as a casadi Function (a Callback) with reverse
    derivatives and a Jacobian. The returned object keeps its derivative callbacks alive."""
    ca = _casadi()
    f = jax.jit(lambda x: jnp.reshape(fn(x), (n_out,)))
    vjp = jax.jit(lambda x, w: jax.vjp(f, x)[1](w)[0])
    jac = jax.jit(jax.jacrev(f))

    def dense(n, m=1):
        return ca.Sparsity.dense(n, m)

    def arr(a, n):
        return jnp.asarray(np.asarray(a, dtype=float).reshape(n))

    class _Base(ca.Callback):
        def __init__(self, fname, ins, outs, evaluate):
            ca.Callback.__init__(self)
            self._ins, self._outs, self._eval = ins, outs, evaluate
            self._keep = []
            self.construct(fname, {})

        def get_n_in(self):
            return len(self._ins)

        def get_n_out(self):
            return len(self._outs)

        def get_sparsity_in(self, i):
            return self._ins[i]

        def get_sparsity_out(self, i):
            return self._outs[i]

        def eval(self, arg):
            return self._eval(arg)

    class _Fn(_Base):
        def has_jacobian(self):
            return True

        def get_jacobian(self, fname, inames, onames, opts):
            J = _Base(fname, [dense(n_in), dense(n_out)], [dense(n_out, n_in)],
                      lambda a: [ca.DM(np.asarray(jac(arr(a[0], n_in))))])
            self._keep.append(J)
            return J

        def has_reverse(self, nadj):
            return nadj == 1

        def get_reverse(self, nadj, fname, inames, onames, opts):
            R = _Base(fname, [dense(n_in), dense(n_out), dense(n_out)], [dense(n_in)],
                      lambda a: [ca.DM(np.asarray(vjp(arr(a[0], n_in), arr(a[2], n_out))))])
            self._keep.append(R)
            return R

    return _Fn(name, [dense(n_in)], [dense(n_out)],
               lambda a: [ca.DM(np.asarray(f(arr(a[0], n_in))))])


def _outputs(sol, names):
    out = []
    for n in names:
        if n.endswith("_mean") and n[:-5] in sol.mean:
            out.append(jnp.reshape(sol.mean[n[:-5]], (1,)))
        elif n in sol.coefficients:
            out.append(sol.coefficients[n])
        else:
            raise FduvlmInputError("outputs", n, "a coefficient ('CL', 'CT', ...) or its period "
                                   f"mean ('CL_mean'); this case has {sorted(sol.coefficients)}")
    return jnp.concatenate(out)


def coefficient_function(case, parameters, outputs=("CL_mean",), name="fduvlm",
                         wake="prescribed", wake_options=None):
    """The solve of ``case`` as a casadi Function ``f(p) -> y``.

    ``wake``: "prescribed" (the case's own wake) or "free" (the periodic free wake of theory
    sec. 14, solved at every evaluation; derivatives by the implicit function theorem, 14.6;
    ``wake_options``: ``tol``, ``method``, ``maxiter`` of
    :func:`fduvlm.core.freewake.solve_case_free`).

    ``p``: the design parameters concatenated in order (sizes from their shapes);
    ``y``: the requested outputs concatenated in order ("X_mean" is one value, "X" the 2N+1
    instance values). Returns ``(function, p0, layout)`` with ``p0`` the case's current
    parameter values and ``layout`` the ``(name, size)`` of every output block.
    """
    from .errors import check_choice

    case.validate()
    check_choice("wake", wake, ("prescribed", "free"))
    if wake == "free":
        from .core.freewake import solve_case_free

        opts = dict(wake_options or {})

        def solver(c):
            return solve_case_free(c, **opts)[0]
    else:
        solver = solve_case
    params = tuple(parameters)
    p0 = [np.asarray(v, dtype=float).reshape(-1) for v in _params.check(case, params)]
    sizes = [v.size for v in p0]
    cuts = np.cumsum([0] + sizes)

    def fn(x):
        vals = [x[cuts[i]:cuts[i + 1]] for i in range(len(params))]
        return _outputs(solver(_params.apply(case, params, vals)), outputs)

    x0 = jnp.asarray(np.concatenate(p0) if p0 else np.zeros(0))
    y0 = jax.eval_shape(fn, x0)
    M = case.n_instances
    layout = [(n, 1 if n.endswith("_mean") else M) for n in outputs]
    return jax_callback(fn, x0.shape[0], y0.shape[0], name), np.asarray(x0), layout
