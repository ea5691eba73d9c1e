"""The force-free wake as an OpenMDAO problem: ScipyOptimizeDriver on the group's wake
objective reaches the optimum of the direct optimiser (fduvlm.forcefree.optimize_wake)."""

import numpy as np
import openmdao.api as om
import pytest

from fduvlm.cases import rotor_case
from fduvlm.core.wake import WakeShape
from fduvlm.forcefree import optimize_wake
from fduvlm.openmdao import UVLMGroup


@pytest.mark.slow
def test_driver_matches_direct_optimiser():
    case = rotor_case(nc=1, ns=4, harmonics=1, rows=12, blades=2)
    case = case.replace(wake_shape=WakeShape.prescribed("cylindrical", free=("Dr",), ncp=4,
                                                        ncp_span=2))
    reg = {"Dr": 1e-3}
    direct = optimize_wake(case, method="lbfgs", maxiter=300, gtol=1e-9, ftol=1e-14, reg=reg)
    assert direct.converged

    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=case, regularization=reg), promotes=["*"])
    prob.driver = om.ScipyOptimizeDriver(optimizer="L-BFGS-B", maxiter=300, tol=1e-14,
                                         disp=False)
    prob.driver.opt_settings["gtol"] = 1e-9
    prob.model.add_design_var("wake_cp")
    prob.model.add_objective("wake_objective")
    prob.setup(mode="rev")
    prob.run_model()
    np.testing.assert_allclose(prob["wake_objective"], direct.objective_initial, rtol=1e-10)
    result = prob.run_driver()
    assert result.success, result.message
    np.testing.assert_allclose(prob["wake_objective"], direct.objective_final, rtol=1e-8)
    np.testing.assert_allclose(prob["wake_cp"], direct.x, atol=1e-6)
    assert direct.objective_final < 0.9 * direct.objective_initial
