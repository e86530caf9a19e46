"""The fluid solver from Python: nodal-field views without copies, boundary conditions and forcing as
callables of (x, t) or constants, and Python exceptions raised inside callables."""
import filecmp

import numpy as np
import pytest

import grainflow

L, H = 1.0, 0.5      # channel [m]
U_MAX = 0.3          # peak inflow velocity [m/s]
MU = 0.1             # dynamic viscosity [Pa s]

GEO = f"""
Point(1) = {{0, 0, 0}}; Point(2) = {{{L}, 0, 0}}; Point(3) = {{{L}, {H}, 0}}; Point(4) = {{0, {H}, 0}};
Line(1) = {{1, 2}}; Line(2) = {{2, 3}}; Line(3) = {{3, 4}}; Line(4) = {{4, 1}};
Transfinite Curve{{1, 3}} = 33; Transfinite Curve{{2, 4}} = 17;
Curve Loop(1) = {{1, 2, 3, 4}};
Plane Surface(1) = {{1}};
Transfinite Surface{{1}};
Physical Curve("inlet") = {{4}};
Physical Curve("outlet") = {{2}};
Physical Curve("walls") = {{1, 3}};
Physical Surface("fluid") = {{1}};
"""

STEADY = f"""
dim = 2
title = "channel"
gravity = [0.0, 0.0]
[fluid]
mesh = "channel.geo"
density = 1.0
viscosity = {MU}
mode = "stokes"
steady = true
[[fluid.boundaries]]
name = "inlet"
type = "velocity"
velocity = [{U_MAX}, 0.0]
profile = "parabolic"
[[fluid.boundaries]]
name = "outlet"
type = "open"
[[fluid.boundaries]]
name = "walls"
type = "wall"
"""

# Transient Navier-Stokes with the inflow ramped up over 0.2 s (0.5 (1 - cos(pi t / T))).
TRANSIENT = STEADY.replace('mode = "stokes"\nsteady = true', 'max_iterations = 2').replace(
    'profile = "parabolic"', 'profile = "parabolic"\nramp_time = 0.2') + """
[time]
dt = 0.05
end = 0.15
[output]
interval = 0.05
progress = false
"""


def parabola(x):
    s = x[1] / H
    return 4 * s * (1 - s)


def write_case(folder, text, name="case.toml"):
    folder.mkdir(exist_ok=True)
    (folder / "channel.geo").write_text(GEO)
    (folder / name).write_text(text)
    return str(folder / name)


def test_views_without_copies_change_the_state(tmp_path):
    path = write_case(tmp_path, TRANSIENT)
    sim = grainflow.Simulation(path, str(tmp_path / "out"), quiet=True)
    f = sim.fluid
    assert isinstance(f, grainflow.FluidSolver2D) and sim.grains is None
    n = f.n_nodes
    assert f.velocity.shape == (n, 2) and f.pressure.shape == (n,) and f.porosity.shape == (n,)
    assert f.solid_flux.shape == (n, 2) and f.nodes.shape == (n, 2)
    # The views share memory with the solver: a second view sees what the first wrote.
    f.velocity[:, 0] = 0.25
    f.porosity[f.nodes[:, 0] > 0.5] = 0.7
    assert np.all(sim.fluid.velocity[:, 0] == 0.25)
    assert np.count_nonzero(sim.fluid.porosity == 0.7) > 0
    assert np.shares_memory(f.velocity, sim.fluid.velocity)
    with pytest.raises(ValueError):
        f.nodes[0, 0] = 1.0  # the mesh is read-only
    sim.step()
    assert sim.fluid.time == pytest.approx(0.05)


def test_written_porosity_equal_to_the_case_region_gives_the_same_run(tmp_path):
    path = write_case(tmp_path, TRANSIENT)
    sim = grainflow.Simulation(path, str(tmp_path / "a"), quiet=True)
    inside = sim.fluid.nodes[:, 0] >= 0.5 - 1.5e-9  # the box test of fluid_case.cpp: 1e-9 of its width
    sim.fluid.porosity[inside] = 0.7
    sim.fluid.velocity[:, 0] = 0.25
    sim.run()
    region = TRANSIENT.replace("[[fluid.boundaries]]", """initial_velocity = [0.25, 0.0]
[[fluid.regions]]
min = [0.5, -1.0]
max = [2.0, 1.0]
porosity = 0.7
[[fluid.boundaries]]""", 1)
    other = grainflow.Simulation(write_case(tmp_path / "region", region), str(tmp_path / "b"), quiet=True)
    other.run()
    assert np.array_equal(sim.fluid.porosity, other.fluid.porosity)
    assert np.array_equal(sim.fluid.velocity, other.fluid.velocity)
    assert np.array_equal(sim.fluid.pressure, other.fluid.pressure)


def test_callable_inflow_reproduces_poiseuille(tmp_path):
    # Steady Stokes with the parabolic inflow given as a Python callable: the flow is Poiseuille's,
    # u = U_max 4 y (H - y) / H^2 everywhere, dp/dx = -8 mu U_max / H^2. Velocity to 1% of the peak,
    # as the C++ test Poiseuille.Channel2D (P1 nodal error O(h^2) at 16 cells across).
    path = write_case(tmp_path, STEADY.replace('profile = "parabolic"', "").replace(f"[{U_MAX}, 0.0]", "[0.0, 0.0]"))
    sim = grainflow.Simulation(path, str(tmp_path / "out"), quiet=True)
    calls = []

    def inflow(x, t):
        calls.append(t)
        return [U_MAX * parabola(x), 0.0]

    sim.fluid.set_velocity("inlet", inflow)
    sim.step()  # the steady solve
    assert calls, "the callable was not called"
    x, u, p = sim.fluid.nodes, sim.fluid.velocity, sim.fluid.pressure
    exact = U_MAX * 4 * x[:, 1] * (H - x[:, 1]) / H**2
    assert np.max(np.abs(u[:, 0] - exact)) < 0.01 * U_MAX
    assert np.max(np.abs(u[:, 1])) < 0.01 * U_MAX
    # The pressure gradient between x = L/4 and 3L/4 on the axis, to 1% (measured 0.75%; the
    # pressure next to the open outlet is off by 1% of the drop, so the ends are left out).
    G = 8 * MU * U_MAX / H**2
    axis = np.isclose(x[:, 1], H / 2)
    p_quarter = p[axis & np.isclose(x[:, 0], L / 4)]
    p_three_quarters = p[axis & np.isclose(x[:, 0], 3 * L / 4)]
    assert len(p_quarter) == 1 and len(p_three_quarters) == 1
    assert (p_quarter[0] - p_three_quarters[0]) / (L / 2) == pytest.approx(G, rel=0.01)
    # The flux through the outlet is the inflow's, Q = 2/3 U_max H (to 1%).
    assert sim.fluid.flux("outlet") == pytest.approx(2.0 / 3.0 * U_MAX * H, rel=0.01)


def test_torque_on_the_channel_walls_about_its_mid_line_vanishes(tmp_path):
    # Solver.torque (session 28): the moment of the node forces that Solver.force sums. Poiseuille flow is symmetric
    # under y -> H - y: about a point of the mid-line y = H/2 the walls' shear moments (arms -+H/2, equal forces) and
    # their pressure moments (p independent of y) cancel; the transfinite mesh's diagonals break the symmetry at the
    # discretisation level only (asserted 1e-3 of H/2 |F_x|, measured 1e-5). About any other point c it is T - c x F
    # to round-off (so about the origin -H/2 F_x), and the monitors' torque_walls_z is the torque about the origin.
    path = write_case(tmp_path, STEADY)
    sim = grainflow.Simulation(path, str(tmp_path / "out"), quiet=True)
    sim.step()  # the steady solve
    f = sim.fluid.force("walls")
    mid = sim.fluid.torque("walls", [0.3, H / 2])
    assert len(mid) == 1
    assert abs(mid[0]) < 1e-3 * H / 2 * abs(f[0])
    for c in ([0.0, 0.0], [-2.0, 1.5]):
        d = [c[0] - 0.3, c[1] - H / 2]
        expected = mid[0] - (d[0] * f[1] - d[1] * f[0])
        assert sim.fluid.torque("walls", c)[0] == pytest.approx(expected, abs=1e-14)
    lines = (tmp_path / "out" / "monitors.csv").read_text().splitlines()
    row = dict(zip(lines[0].split(","), lines[-1].split(",")))
    assert float(row["torque_walls_z"]) == pytest.approx(sim.fluid.torque("walls", [0.0, 0.0])[0], rel=1e-15)
    with pytest.raises(grainflow.Error, match="torque's centre must have 2 components"):
        sim.fluid.torque("walls", [0.0, 0.0, 0.0])


def test_callable_of_x_and_t_equals_the_case_file_condition(tmp_path):
    # The case's ramped parabolic inflow written as a Python callable: the same run to round-off
    # (the arrays agree to 1e-12 of the peak: the same formula evaluated in the same order).
    plain = TRANSIENT.replace('profile = "parabolic"\nramp_time = 0.2', "").replace(f"[{U_MAX}, 0.0]", "[0.0, 0.0]")
    sim = grainflow.Simulation(write_case(tmp_path / "py", plain), str(tmp_path / "py-out"), quiet=True)

    def inflow(x, t):
        r = 1.0 if t >= 0.2 else 0.5 * (1 - np.cos(np.pi * t / 0.2))
        return [r * parabola(x) * U_MAX, 0.0]

    sim.fluid.set_velocity("inlet", inflow)
    sim.run()
    ref = grainflow.Simulation(write_case(tmp_path / "case", TRANSIENT), str(tmp_path / "case-out"), quiet=True)
    ref.run()
    assert sim.time == ref.time
    assert np.allclose(sim.fluid.velocity, ref.fluid.velocity, rtol=0, atol=1e-12 * U_MAX)
    assert np.allclose(sim.fluid.pressure, ref.fluid.pressure, rtol=0, atol=1e-12 * np.abs(ref.fluid.pressure).max())


def test_constant_and_callable_body_force_equal_gravity(tmp_path):
    # rho g as a body force (a constant, then a callable of (x, t)) is the case's gravity (eps = 1).
    g = [0.0, -2.0]
    ref = grainflow.Simulation(write_case(tmp_path / "g", TRANSIENT.replace("gravity = [0.0, 0.0]", f"gravity = {g}")),
                               str(tmp_path / "g-out"), quiet=True)
    ref.run()
    for name, force in [("constant", g), ("callable", lambda x, t: [0.0, -2.0])]:
        sim = grainflow.Simulation(write_case(tmp_path / name, TRANSIENT), str(tmp_path / (name + "-out")), quiet=True)
        sim.fluid.set_body_force(force)
        sim.run()
        assert np.allclose(sim.fluid.velocity, ref.fluid.velocity, rtol=0, atol=1e-12), name
        assert np.allclose(sim.fluid.pressure, ref.fluid.pressure, rtol=0, atol=1e-12), name


def test_python_exceptions_in_callables_reach_the_caller(tmp_path):
    sim = grainflow.Simulation(write_case(tmp_path, TRANSIENT), str(tmp_path / "out"), quiet=True)

    def bad_inflow(x, t):
        raise ValueError("no inflow today")

    sim.fluid.set_velocity("inlet", bad_inflow)
    with pytest.raises(ValueError, match="no inflow today"):
        sim.step()
    sim.fluid.set_velocity("inlet", [0.1, 0.0])

    def bad_force(x, t):  # called on the assembly's threads
        raise KeyError("force")

    sim.fluid.set_body_force(bad_force)
    with pytest.raises(KeyError):
        sim.step()
    sim.fluid.set_body_force(None)
    with pytest.raises(grainflow.Error, match="velocity of boundary inlet must have 2 components"):
        sim.fluid.set_velocity("inlet", [1.0, 2.0, 3.0])
    with pytest.raises(grainflow.Error, match="no physical|unknown|not a physical"):
        sim.fluid.set_velocity("nowhere", [1.0, 0.0])
    sim.fluid.porosity[3] = 0.0
    with pytest.raises(grainflow.Error, match=r"porosity 0\.0+ outside \(0, 1\]"):
        sim.step()
    sim.fluid.porosity[3] = 1.0
    sim.step()


def test_fluid_restart_from_python_matches_the_uninterrupted_run(tmp_path):
    path = write_case(tmp_path, TRANSIENT)
    first = grainflow.Simulation(path, str(tmp_path / "first"), quiet=True)
    first.advance_to(0.1)
    first.checkpoint()
    del first
    resumed = grainflow.Simulation.restart(str(tmp_path / "first"), quiet=True)
    assert resumed.step_index == 2
    resumed.run()
    whole = grainflow.Simulation(path, str(tmp_path / "whole"), quiet=True)
    whole.run()
    assert filecmp.cmp(tmp_path / "first" / "checkpoint.bin", tmp_path / "whole" / "checkpoint.bin", shallow=False)


# GMRES allowed one iteration gives up on every reuse: after two such solves in a row the solver backs
# off for four direct solves, so the step report's three factorisation counters all move.
BACKING_OFF = TRANSIENT.replace("max_iterations = 2", "max_iterations = 2\nreuse_max_iterations = 1\n"
                                "reuse_backoff_after = 2\nreuse_backoff_first = 4").replace("end = 0.15", "end = 0.25")


def test_last_report_has_the_monitors_factorisation_counts(tmp_path):
    path = write_case(tmp_path, BACKING_OFF)
    sim = grainflow.Simulation(path, str(tmp_path / "out"), quiet=True)
    reports = []
    while not sim.finished:
        sim.step()
        reports.append(sim.fluid.last_report)
    lines = (tmp_path / "out" / "monitors.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in lines[1:]][-len(reports):]
    assert len(rows) == len(reports) == 5
    for report, row in zip(reports, rows):
        assert report["n_iterations"] == int(float(row["iterations"]))
        assert report["n_factorisations"] == int(float(row["factorisations"]))
        assert report["n_backoff_solves"] == int(float(row["backoff_solves"]))
        assert report["backoff_solves_left"] == int(float(row["backoff_solves_left"]))
    # The case backs off (else the counters would not be tested).
    assert any(r["n_backoff_solves"] > 0 for r in reports)
    assert any(r["backoff_solves_left"] > 0 for r in reports)
