#!/usr/bin/env python3
"""2D hinged gate from Python: the case file's gate and pile, stepped by a loop written here.

    python3 examples/hinged-gate-2d/run.py -o out/gate-py [--set key=value ...]

Writes the same output directory as `grainflow run examples/hinged-gate-2d/case.toml -o out/gate-py`
(tested: python/tests/test_examples.py) and prints, every 0.1 s, the gate's angle and angular velocity
(GrainSystem.fixed_set_angle, fixed_set_angular_velocity) and the grains' torque on it about its hinge.
"""
import argparse
import pathlib

import grainflow

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("-o", "--output", default="out/gate-py")
parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="as grainflow run --set")
parser.add_argument("--quiet", action="store_true")
args = parser.parse_args()

case = pathlib.Path(__file__).with_name("case.toml")
sim = grainflow.Simulation(str(case), args.output, args.set, quiet=args.quiet)
grains = sim.grains
gate = sim.fixed_tags.index("gate")
t = 0.0
while not sim.finished:
    t = min(t + 0.1, sim.end_time)
    sim.advance_to(t)
    if not args.quiet:
        torque = grains.fixed_torque[gate, 0] if len(grains.fixed_torque) else 0.0
        print(f"t = {sim.time:4.2f} s   gate at {grains.fixed_set_angle(gate):7.4f} rad, "
              f"{grains.fixed_set_angular_velocity(gate):8.4f} rad/s   grains' torque {torque:8.4f} N m/m")
summary = sim.close()
if not args.quiet:
    print(f"done: {summary['n_steps']} steps; output in {summary['output_dir']}")
