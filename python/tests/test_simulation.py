"""A time loop written in Python (grainflow.Simulation): the same files as `grainflow run`, restart,
extra output and checkpoints, views of the state, and the CLI's error messages."""
import filecmp
import subprocess

import numpy as np
import pytest

import grainflow

SMALL = """
dim = 2
title = "small"
[time]
dt = 2e-3
end = 0.02
[output]
interval = 0.01
checkpoint_interval = 0.01
progress = false
[[grains]]
generator = "lattice"
min = [0.1, 0.1]
max = [0.4, 0.3]
radius = 0.02
[[boundaries]]
name = "box"
shape = "box"
min = [0.0, 0.0]
max = [0.5, 0.5]
"""

# Files a run writes that depend only on the physics (log.txt holds wall times and paths).
SAME_BYTES = ["case.toml", "grains.pvd", "contacts.pvd", "boundaries.pvd", "checkpoint.bin", "final.png",
              "grains_000000.vtp", "grains_000001.vtp", "grains_000002.vtp", "contacts_000002.vtp"]


def monitors_without_wall_time(path):
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    keep = [k for k, name in enumerate(header) if name != "wall_time"]
    return [[row.split(",")[k] for k in keep] for row in lines]


def assert_same_run(a, b, names=SAME_BYTES):
    for name in names:
        assert filecmp.cmp(a / name, b / name, shallow=False), name
    assert monitors_without_wall_time(a / "monitors.csv") == monitors_without_wall_time(b / "monitors.csv")


@pytest.fixture
def case_file(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture
def cli_run(tmp_path, case_file, cli):
    out = tmp_path / "cli"
    subprocess.run([str(cli), "run", str(case_file), "-o", str(out)], check=True, capture_output=True)
    return out


def test_user_loop_writes_the_files_of_the_cli(tmp_path, case_file, cli_run):
    out = tmp_path / "loop"
    sim = grainflow.Simulation(str(case_file), str(out), quiet=True)
    assert sim.step_index == 0 and sim.time == 0.0 and sim.n_steps == 10
    notes = []
    while not sim.finished:
        notes.append(sim.step())
    assert len(notes) == 10 and notes[-1].endswith("contacts")
    assert sim.time == pytest.approx(0.02, abs=1e-15)
    summary = sim.close()
    assert summary["n_steps"] == 10 and summary["n_bodies"] > 0
    assert_same_run(out, cli_run)


def test_advance_to_then_run_writes_the_files_of_the_cli(tmp_path, case_file, cli_run):
    out = tmp_path / "advance"
    sim = grainflow.Simulation(grainflow.load_case(str(case_file)), str(out), quiet=True)
    assert sim.advance_to(0.006) == 3
    assert sim.step_index == 3 and sim.time == pytest.approx(0.006)
    assert sim.advance_to(0.006) == 0  # already there
    summary = sim.run()
    assert summary["t_end"] == pytest.approx(0.02)
    assert_same_run(out, cli_run)


def test_restart_from_python_continues_bit_for_bit(tmp_path, case_file):
    first = tmp_path / "first"
    sim = grainflow.Simulation(str(case_file), str(first), quiet=True)
    sim.advance_to(0.014)
    sim.checkpoint()  # between the cadence's checkpoints (0.01, 0.02)
    del sim
    resumed = grainflow.Simulation.restart(str(first), ["time.end=0.04"], quiet=True)
    assert resumed.step_index == 7 and resumed.time == pytest.approx(0.014)
    resumed.run()
    whole = tmp_path / "whole"
    grainflow.Simulation(str(case_file), str(whole), ["time.end=0.04"], quiet=True).run()
    assert filecmp.cmp(first / "checkpoint.bin", whole / "checkpoint.bin", shallow=False)


def test_extra_output_is_numbered_after_the_last(tmp_path, case_file):
    out = tmp_path / "extra"
    sim = grainflow.Simulation(str(case_file), str(out), quiet=True)
    sim.step()
    sim.write_output()
    assert (out / "grains_000001.vtp").exists()
    sim.run()
    # 0 (initial), 1 (extra, step 1), 2 and 3 (steps 5 and 10)
    assert sorted(p.name for p in out.glob("grains_*.vtp"))[-1] == "grains_000003.vtp"
    assert (out / "grains.pvd").read_text().count("<DataSet") == 4


def test_state_views_edit_the_run(tmp_path, case_file):
    sim = grainflow.Simulation(str(case_file), str(tmp_path / "views"), quiet=True)
    assert sim.fluid is None
    g = sim.grains
    assert isinstance(g, grainflow.GrainSystem2D)
    v = g.v
    v[:] = 0.0
    v[:, 0] = 0.1  # every grain moves right, no contact yet: lattice spacing is one diameter
    x0 = np.array(g.x)
    g.gravity = [0.0, 0.0]
    sim.step()
    assert np.allclose(np.asarray(sim.grains.x)[:, 0] - x0[:, 0], 0.1 * 2e-3, rtol=1e-9, atol=1e-12)


def test_errors_have_the_cli_messages(tmp_path, case_file, cli):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("radius = 0.02", "radius = -0.02"))
    with pytest.raises(grainflow.Error) as e:
        grainflow.Simulation(str(bad), str(tmp_path / "bad"))
    r = subprocess.run([str(cli), "run", str(bad), "-o", str(tmp_path / "bad-cli")], capture_output=True, text=True)
    assert r.returncode != 0
    assert f"grainflow: error: {e.value}" in r.stderr

    sim = grainflow.Simulation(str(case_file), str(tmp_path / "past"), quiet=True)
    with pytest.raises(grainflow.Error, match=r"cannot advance to t = 1 s, past time.end = 0.02 s.*raise time.end"):
        sim.advance_to(1.0)
    sim.run()
    with pytest.raises(grainflow.Error, match="the run has reached its last step"):
        sim.step()
    with pytest.raises(grainflow.Error, match="no case.toml in the output directory"):
        grainflow.Simulation.restart(str(tmp_path / "nothing"))
    with pytest.raises(grainflow.Error, match="overrides apply to a case file's path"):
        grainflow.Simulation(grainflow.load_case(str(case_file)), str(tmp_path / "x"), ["time.end=1"])


BED_GEO = """h = 0.004;
Point(1) = {0, 0, 0, h}; Point(2) = {0.02, 0, 0, h}; Point(3) = {0.02, 0.04, 0, h}; Point(4) = {0, 0.04, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("walls") = {1, 2, 3, 4};
Physical Surface("fluid") = {1};
"""

BED = """
dim = 2
title = "fixed bed in water"
[time]
dt = 2e-3
end = 0.004
[output]
interval = 0.004
progress = false
[[grains]]
generator = "lattice"
min = [0.0005, 0.0001]
max = [0.0195, 0.0012]
radius = 5e-4
fixed = true
tag = "bed"
[[boundaries]]
name = "box"
shape = "box"
min = [0.0, 0.0]
max = [0.02, 0.04]
[fluid]
mesh = "bed.geo"
density = 1000.0
viscosity = 1e-3
[[fluid.boundaries]]
name = "walls"
type = "wall"
"""


def test_fixed_fluid_force_of_a_bed_in_water_at_rest_is_archimedes(tmp_path):
    # Simulation.fixed_fluid_force (docs/coupling.md, "The fluid's force on fixed sets"): a fixed bed of 18
    # beads in water at rest (no free grain: nothing moves) carries the fluid's hydrostatic pressure force,
    # Archimedes' 18 pi r^2 rho g upward (the P1 pressure holds the hydrostatic field exactly: 1e-9
    # relative), the monitors' fluid_force_bed_* in the same step; no torque (central forces).
    (tmp_path / "bed.geo").write_text(BED_GEO)
    (tmp_path / "bed.toml").write_text(BED)
    sim = grainflow.Simulation(str(tmp_path / "bed.toml"), str(tmp_path / "out"), quiet=True)
    assert sim.fixed_tags == ["bed"]
    assert sim.fixed_fluid_force.shape == (0, 2)  # before the first step
    sim.step()
    archimedes = 18 * np.pi * 5e-4**2 * 1000.0 * 9.81
    assert sim.fixed_fluid_force.shape == (1, 2)
    assert sim.fixed_fluid_force[0, 0] == pytest.approx(0.0, abs=1e-9 * archimedes)
    assert sim.fixed_fluid_force[0, 1] == pytest.approx(archimedes, rel=1e-9)
    assert sim.fixed_fluid_torque.shape == (1, 1)
    assert sim.fixed_fluid_torque[0, 0] == pytest.approx(0.0, abs=1e-9 * archimedes * 5e-4)
    force = sim.fixed_fluid_force.copy()
    sim.close()
    lines = (tmp_path / "out" / "monitors.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = [float(x) for x in lines[2].split(",")]
    assert row[header.index("fluid_force_bed_y")] == force[0, 1]


def test_fixed_set_with_a_free_axis_from_python(tmp_path):
    # A plate free along y ([[grains]] free = ["y"], load, mass; docs/grains.md, "Fixed sets: motion
    # times, free directions") on nothing accelerates at (F + M g) / M exactly (to round-off, 1e-12);
    # GrainSystem.fixed_set_velocity and fixed_set_position read it (the monitors' velocity_<tag>_y,
    # position_<tag>_y); its imposed x velocity is kept.
    case = tmp_path / "plate.toml"
    case.write_text("""dim = 2
[time]
dt = 1e-3
end = 0.05
[output]
interval = 0.05
checkpoint_interval = 0
[[grains]]
generator = "lattice"
min = [0.0, -0.001]
max = [0.01, 0.001]
radius = 1e-3
fixed = true
velocity = [0.2, 0.0]
free = ["y"]
load = [0.0, 0.5]
mass = 0.02
tag = "plate"
""")
    sim = grainflow.Simulation(str(case), str(tmp_path / "out"), [], quiet=True)
    group = sim.fixed_tags.index("plate")
    while not sim.finished:
        sim.step()
    a = (0.5 - 0.02 * 9.81) / 0.02
    v = sim.grains.fixed_set_velocity(group)
    assert v[1] == pytest.approx(a * sim.time, rel=1e-12)
    assert v[0] == 0.2
    assert sim.grains.fixed_set_position(group)[1] > 0.4 * a * sim.time**2


def test_freely_rotating_set_from_python(tmp_path):
    # A row of disks turning freely about its centre of mass ([[grains]] free_rotation, torque; docs/grains.md,
    # "Fixed sets: motion times, free directions") on nothing spins up at T / I exactly (to round-off,
    # 1e-12), I = sum (m r^2 / 2 + m d^2) about the centre; GrainSystem.fixed_set_angular_velocity and
    # fixed_set_angle read it (the monitors' angular_velocity_<tag>, angle_<tag>); its centre stays (velocity 0).
    case = tmp_path / "vane.toml"
    case.write_text("""dim = 2
[time]
dt = 1e-3
end = 0.05
[output]
interval = 0.05
checkpoint_interval = 0
[[grains]]
generator = "lattice"
min = [0.0, -0.001]
max = [0.01, 0.001]
radius = 1e-3
fixed = true
free_rotation = true
torque = 1e-4
tag = "vane"
""")
    sim = grainflow.Simulation(str(case), str(tmp_path / "out"), [], quiet=True)
    group = sim.fixed_tags.index("vane")
    x = np.array(sim.grains.x)
    m = 2500 * np.pi * 1e-3**2
    inertia = sum(0.5 * m * 1e-3**2 + m * (xi[0] - x[:, 0].mean()) ** 2 for xi in x)
    while not sim.finished:
        sim.step()
    w = sim.grains.fixed_set_angular_velocity(group)
    assert w == pytest.approx(1e-4 / inertia * sim.time, rel=1e-12)
    assert sim.grains.fixed_set_angle(group) > 0
    assert np.abs(sim.grains.fixed_set_velocity(group)).max() < 1e-12 * w * 0.01
    sim.close()
    lines = (tmp_path / "out" / "monitors.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert "angle_vane" in header and "angular_velocity_vane" in header


def test_freely_rotating_set_angle_accumulates_in_3d(tmp_path):
    # A sphere turning freely about z under a torque T on nothing, one sub-step h a step: symplectic Euler
    # gives w_n = n h T / I and GrainSystem.fixed_set_angle, the angle turned (accumulated, not an
    # orientation's angle mod 4 pi; docs/grains.md, "Fixed sets: motion times, free directions"), is
    # sum h w_k = (T / I) t (t + h) / 2 (Goldstein's (T / I) t^2 / 2 plus the scheme's h t T / (2 I)), to
    # round-off (1e-12 relative), here past 2 pi twice; I = 2/5 m r^2.
    r, h, alpha = 1e-3, 1e-3, 20 * np.pi
    inertia = 0.4 * 2500 * 4 / 3 * np.pi * r**3 * r**2
    case = tmp_path / "ball.toml"
    case.write_text(f"""dim = 3
[time]
dt = {h!r}
end = 0.8
[output]
interval = 0.8
checkpoint_interval = 0
[[grains]]
generator = "lattice"
min = [-0.001, -0.001, -0.001]
max = [0.001, 0.001, 0.001]
radius = 1e-3
fixed = true
free_rotation = true
torque = {alpha * inertia!r}
tag = "ball"
""")
    sim = grainflow.Simulation(str(case), str(tmp_path / "out"), [], quiet=True)
    group = sim.fixed_tags.index("ball")
    assert len(sim.grains.x) == 1
    assert sim.grains.fixed_set_angle(group) == 0.0
    while not sim.finished:
        sim.step()
    t = sim.time
    angle = sim.grains.fixed_set_angle(group)
    assert angle == pytest.approx(0.5 * alpha * t * (t + h), rel=1e-12)
    assert angle > 4 * np.pi
    sim.close()


# The water box of tests/cli/restart_refused_at_load.sh: a fixed bead 6 mm wide in a mesh of h = 4 mm (OCM takes it).
BOX_GEO = """h = 0.004;
Point(1) = {0, 0, 0, h}; Point(2) = {0.02, 0, 0, h}; Point(3) = {0.02, 0.04, 0, h}; Point(4) = {0, 0.04, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("walls") = {2, 3, 4};
Physical Surface("fluid") = {1};
"""

WIDE_BEAD = """dim = 2
[time]
dt = 2e-3
end = 0.004
[output]
interval = 0.002
checkpoint_interval = 0.004
[[grains]]
generator = "single"
position = [0.012, 0.02]
radius = 3e-3
fixed = true
[[boundaries]]
name = "box"
shape = "box"
min = [0.0, 0.0]
max = [0.02, 0.04]
open_top = false
[fluid]
mesh = "box.geo"
density = 1000.0
viscosity = 1e-3
[[fluid.boundaries]]
name = "bottom"
type = "wall"
[[fluid.boundaries]]
name = "walls"
type = "wall"
[coupling]
drag = "di_felice"
porosity = "ocm"
"""


def test_restart_switching_to_pcm_with_wide_grains_is_refused_at_load_as_by_the_cli(tmp_path, cli):
    # Simulation.restart with a --set to PCM (or the predictor-corrector) and grains wider than their elements at
    # the checkpoint raises the CLI's refusal at load, and every file of the output folder is as before (the run
    # made by the CLI: this process has no log file of that folder open). Before, Simulation.restart returned and
    # only the first step refused.
    (tmp_path / "box.geo").write_text(BOX_GEO)
    (tmp_path / "case.toml").write_text(WIDE_BEAD)
    out = tmp_path / "out"
    subprocess.run([str(cli), "run", str(tmp_path / "case.toml"), "-o", str(out), "-q"], check=True, capture_output=True)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for setting in ["coupling.porosity=pcm", "coupling.scheme=predictor_corrector"]:
        with pytest.raises(grainflow.Error) as e:
            grainflow.Simulation.restart(str(out), [setting, "time.end=0.01"], quiet=True)
        assert "at t = 0.004 s (the restart's checkpoint, before step 3): " in str(e.value)
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        r = subprocess.run([str(cli), "restart", str(out), "-q", "--set", setting, "--set", "time.end=0.01"],
                           capture_output=True, text=True)
        assert r.returncode == 1
        assert f"grainflow: error: {e.value}\n" in r.stderr
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_simulation_closed_or_dropped_leaves_its_log_txt_to_no_later_refused_restart(tmp_path):
    # A Simulation closes its log.txt when closed (run() ends with close()) or dropped, so that a restart of its
    # folder refused at load in the same process leaves every file, log.txt included, as before: as the CLI's
    # (a new process). Before, the log stayed open and the refused restart's set-up ("fluid mesh ...") was
    # appended to log.txt.
    (tmp_path / "box.geo").write_text(BOX_GEO)
    (tmp_path / "case.toml").write_text(WIDE_BEAD)

    def refused_restart_leaves_the_files(out):
        before = {p.name: p.read_bytes() for p in out.iterdir()}
        assert "log.txt" in before and "checkpoint.bin" in before
        with pytest.raises(grainflow.Error, match="the restart's checkpoint, before step 3"):
            grainflow.Simulation.restart(str(out), ["coupling.porosity=pcm"], quiet=True)
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before, out.name

    ran = tmp_path / "ran"
    sim = grainflow.Simulation(str(tmp_path / "case.toml"), str(ran), quiet=True)
    sim.run()  # closed by run(); sim kept
    refused_restart_leaves_the_files(ran)
    assert sim.finished
    dropped = tmp_path / "dropped"
    other = grainflow.Simulation(str(tmp_path / "case.toml"), str(dropped), quiet=True)
    other.advance_to(0.004)  # its checkpoint; not closed
    del other
    refused_restart_leaves_the_files(dropped)
