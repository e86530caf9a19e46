#!/usr/bin/env python3
"""A loaded porous piston in water from Python: the case file's piston (a free fixed set) and bed,
stepped by a loop written here that prints the piston's height, velocity and the water's force on it
as it sinks at its terminal velocity and lands on the bed.

    python3 examples/porous-piston-2d/run.py -o out/porous-piston-py [--set key=value ...]

Writes the same output directory as `grainflow run examples/porous-piston-2d/case.toml -o
out/porous-piston-py` (tested: python/tests/test_examples.py).
"""
import argparse
import pathlib

import grainflow

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("-o", "--output", default="out/porous-piston-py")
parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="as grainflow run --set")
parser.add_argument("--quiet", action="store_true")
args = parser.parse_args()

case = pathlib.Path(__file__).with_name("case.toml")
sim = grainflow.Simulation(str(case), args.output, args.set, quiet=args.quiet)
piston = sim.fixed_tags.index("piston")
t = 0.0
while not sim.finished:
    t = min(t + 0.04, sim.end_time)
    sim.advance_to(t)
    if not args.quiet:
        y = sim.grains.fixed_set_position(piston)[1]
        v = sim.grains.fixed_set_velocity(piston)[1]
        f = sim.fixed_fluid_force[piston, 1]
        print(f"t = {sim.time:4.2f} s   piston at {y * 1e3:5.2f} mm   v = {v * 100:6.2f} cm/s   "
              f"water's force {f:6.3f} N/m")
summary = sim.close()
if not args.quiet:
    print(f"done: {summary['n_steps']} steps; output in {summary['output_dir']}")
