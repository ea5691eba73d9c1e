"""PteraSoftware (5.x) on the paper's case, for bench_first_answer.py: an AR-4 rectangular
flat plate (span 4 m, chord 1 m, 4 x 16 panels: 4 x 8 on each half), plunging with amplitude
c/4 at k = 0.5 in a 10 m/s freestream at alpha = 0, prescribed wake, dt = T/STEPS,
PERIODS periods (argv: STEPS PERIODS). Prints one JSON line: import and solve times (s)
and the final-period mean and amplitude of CL. Run with PteraSoftware's own interpreter."""

import json
import sys
import time

t0 = time.perf_counter()
import numpy as np  # noqa: E402
import pterasoftware as ps  # noqa: E402

t_import = time.perf_counter() - t0
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 32
periods = int(sys.argv[2]) if len(sys.argv) > 2 else 4
V, c, k = 10.0, 1.0, 0.5
omega = 2 * k * V / c
T = 2 * np.pi / omega
t1 = time.perf_counter()
foil = ps.geometry.airfoil.Airfoil(name="naca0001")
root = ps.geometry.wing_cross_section.WingCrossSection(
    airfoil=foil, num_spanwise_panels=8, chord=c, spanwise_spacing="uniform",
    control_surface_symmetry_type="symmetric")
tip = ps.geometry.wing_cross_section.WingCrossSection(
    airfoil=foil, num_spanwise_panels=None, chord=c, Lp_Wcsp_Lpp=(0.0, 2.0, 0.0),
    control_surface_symmetry_type="symmetric")
wing = ps.geometry.wing.Wing(
    wing_cross_sections=[root, tip], symmetric=True, symmetryNormal_G=(0.0, 1.0, 0.0),
    symmetryPoint_G_Cg=(0.0, 0.0, 0.0), num_chordwise_panels=4, chordwise_spacing="uniform")
plane = ps.geometry.airplane.Airplane(wings=[wing], s_ref=4.0, c_ref=c, b_ref=4.0)
wm = ps.movements.wing_movement.WingMovement(
    base_wing=plane.wings[0],
    wing_cross_section_movements=[
        ps.movements.wing_cross_section_movement.WingCrossSectionMovement(
            base_wing_cross_section=x) for x in plane.wings[0].wing_cross_sections],
    ampLer_Gs_Cgs=(0.0, 0.0, 0.25 * c), periodLer_Gs_Cgs=(0.0, 0.0, T))
am = ps.movements.airplane_movement.AirplaneMovement(base_airplane=plane, wing_movements=[wm])
op = ps.operating_point.OperatingPoint(rho=1.225, vCg__E=V, alpha=0.0)
opm = ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op)
mv = ps.movements.movement.Movement(airplane_movements=[am], operating_point_movement=opm,
                                    delta_time=T / steps, num_cycles=periods)
problem = ps.problems.UnsteadyProblem(movement=mv)
solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(problem)
solver.run(prescribed_wake=True, calculate_streamlines=False, show_progress=False)
t_solve = time.perf_counter() - t1
cl = [-float(sp.airplanes[0].forceCoefficients_W[2])  # lift is -z in wind axes
      for sp in solver.steady_problems[-steps:]]
print(json.dumps({"import": t_import, "solve": t_solve, "steps": steps * periods,
                  "CL_mean": float(np.mean(cl)),
                  "CL_amplitude": 0.5 * float(np.ptp(cl))}))
