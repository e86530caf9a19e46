#!/usr/bin/env python3
"""Writes the cases of the 2D plane shear cell example (rough plates of fixed disks, no gravity).

    python3 make_case.py pack -o DIR                    # 1. settle the grains under gravity on the bottom plate
    grainflow run DIR/pack.toml -o OUT_PACK
    python3 make_case.py shear --pack OUT_PACK --phi 0.75 -o DIR   # 2. the shear cell at a mean solid fraction
    grainflow run DIR/case.toml -o OUT

The box is periodic along x (period L, a whole number of d = 2 mm). Both plates are rows of L / d
touching fixed disks of diameter d spanning the period exactly (no seam), read from CSV files
(`generator = "csv"`, `fixed = true`): the bottom plate centred at y = 0, at rest (tag "bottom"), the
top plate centred at y = Y_top, moving at +V along x (tag "top"). No gravity, constant volume (the
plates' heights are fixed), so the solid fraction is set by the gap: the free height between the
plates' disks h = Y_top - d is chosen so that N a / (L h) = --phi (N a the grains' total area).

Rigid grains cannot be placed densely at random, so the free grains come from a first run (`pack`):
dropped at random (area fraction 0.4) onto the bottom plate under gravity, settled (1 s); `shear`
reads its last grains_*.vtp (for a dense --phi, less the highest grains that would overlap the top
plate: it says how many) into --layers horizontal slabs, grains-K.csv, each starting at the plane
Couette velocity V (y - d/2) / h of its middle along x (a staircase of the steady profile: the flow
is steady after about 0.3 s instead of 1-3.5 s from rest). Their pack (phi ~ 0.8) lies below the top
plate, the rest of the gap empty: every grain also starts moving up at --lift m/s so that the pack
meets the top plate, whose shear then spreads the grains over the whole gap (a transient left out
of the measurement). `python3 make_case.py pack -o .` and `shear --pack OUT -o .` with the defaults
(and grainflow's run of pack.toml in between) write the files of this folder.
"""
import argparse
import base64
import math
import pathlib
import re

import numpy as np

R_MIN, R_MAX = 0.8e-3, 1.2e-3   # grain radii, uniform: mean diameter d = 2 mm (examples/chute-2d's grains)
D = R_MIN + R_MAX                # plates: fixed disks of diameter d, touching

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("stage", choices=["pack", "shear"])
parser.add_argument("-o", "--out", required=True, help="directory to write the case (and CSV files) into")
parser.add_argument("--count", type=int, default=800, help="pack: number of grains")
parser.add_argument("--length", type=float, default=0.08, help="period L along x [m] (a whole number of d)")
parser.add_argument("--seed", type=int, default=3, help="pack: seed of the random fill")
parser.add_argument("--pack", help="shear: output directory of the pack run")
parser.add_argument("--phi", type=float, default=0.75, help="shear: mean solid fraction N a / (L h)")
parser.add_argument("--speed", type=float, default=1.0, help="shear: top plate's velocity V along x [m/s]")
parser.add_argument("--lift", type=float, default=0.1, help="shear: initial upward velocity of the free grains [m/s]")
parser.add_argument("--layers", type=int, default=8,
                    help="shear: the free grains start in this many horizontal slabs, each at the plane Couette velocity "
                         "of its middle (a staircase of the steady profile: a shorter transient); 1: all at rest along x")
parser.add_argument("--end", type=float, default=10.0, help="shear: simulated time [s]")
parser.add_argument("--pressure", type=float, default=0.0,
                    help="shear: imposed pressure P [Pa] instead of constant volume: the top plate is free along y "
                         "(free = [\"y\"]) under the load -P L, its mass its disks' (it starts at the height of --phi); "
                         "writes case-pressure.toml")
args = parser.parse_args()

L = args.length
n_plate = int(round(L / D))
if abs(n_plate * D - L) > 1e-12:
    raise SystemExit(f"--length must be a whole number of plate disk diameters ({D} m)")
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)


def write_plate(name, y):
    """One fixed disk per d, centred at x = (k + 1/2) d, height y: the last touches the first through the face."""
    rows = "".join(f"{(k + 0.5) * D:.7f},{y:.7f},{D / 2}\n" for k in range(n_plate))
    (out / name).write_text("x,y,r\n" + rows)


def read_last_frame(pack_dir):
    """Centres and radii of the free grains in the last grains_*.vtp of a run (inline base64, UInt64 headers)."""
    pvd = pathlib.Path(pack_dir) / "grains.pvd"
    files = re.findall(r'file="([^"]+)"', pvd.read_text())
    text = (pvd.parent / files[-1]).read_text()
    arrays = {}
    for m in re.finditer(r'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? format="binary">\s*([^<]*)<',
                         text):
        raw = base64.b64decode(m.group(4).strip())
        nbytes = int(np.frombuffer(raw[:8], dtype="<u8")[0])
        dtype = {"Float64": "<f8", "Float32": "<f4", "Int32": "<i4", "Int64": "<i8"}[m.group(1)]
        arrays[m.group(2)] = np.frombuffer(raw[8:8 + nbytes], dtype=dtype).reshape(-1, int(m.group(3) or 1))
    free = arrays["fixed"][:, 0] == 0
    return arrays["Points"][free, :2], arrays["radius"][free, 0]


COMMON = f"""
[periodic]
x = [0.0, {L}]

[time]
dt = 1e-3
end = {{end}}

[output]
interval = 0.01
checkpoint_interval = 0
contacts = false
colour_by = "velocity"

[contact]
friction = 0.5          # grain-grain and grain-plate (examples/chute-2d's)
"""

if args.stage == "pack":
    write_plate("plate-bottom.csv", 0.0)
    area = math.pi * (R_MIN**2 + R_MIN * R_MAX + R_MAX**2) / 3
    top = D + args.count * area / (0.40 * L)
    (out / "pack.toml").write_text(f"""# Stage 1 of the 2D shear cell (generated by make_case.py): {args.count} disks dropped at random onto
# the bottom plate under gravity and settled; make_case.py shear reads its last output.
dim = 2
title = "2D shear cell: the pack"
gravity = [0.0, -9.81]
grains = [
  {{generator = "random", min = [0.0, {D:.4f}], max = [{L}, {top:.4f}], count = {args.count}, radius = {R_MIN}, radius_max = {R_MAX}, distribution = "uniform", seed = {args.seed}}},
  {{generator = "csv", file = "plate-bottom.csv", fixed = true, tag = "bottom"}},
]
""" + COMMON.replace("{end}", "1.0").replace("interval = 0.01", "interval = 0.1"))
else:
    if not args.pack:
        raise SystemExit("shear needs --pack OUT_PACK (the output of the pack run)")
    x, r = read_last_frame(args.pack)
    px = (np.arange(n_plate) + 0.5) * D

    def clearance(x, r, y_top):
        """Smallest gap between a grain and the top plate's disks (through the faces too)."""
        dx = np.abs(x[:, 0:1] - px[None, :])
        dx = np.minimum(dx, L - dx)
        return (np.hypot(dx, x[:, 1:2] - y_top) - r[:, None] - D / 2).min()

    # The top plate at the height of --phi must clear every grain at the start: where the pack's
    # rough surface reaches above it (dense fills), the highest grains are left out one by one.
    order = np.argsort(x[:, 1] + r)
    dropped = 0
    while True:
        keep = order[:len(order) - dropped]
        h = np.sum(math.pi * r[keep]**2) / (args.phi * L)   # free height between the plates' disks
        y_top = h + D
        c = clearance(x[keep], r[keep], y_top)
        if c > 0:
            break
        dropped += 1
    x, r = x[np.sort(keep)], r[np.sort(keep)]
    write_plate("plate-bottom.csv", 0.0)
    write_plate("plate-top.csv", y_top)
    # the free grains in --layers slabs of equal height of the pack, one CSV set each, at the velocity
    # V (y - d/2) / h of the slab's middle along x and --lift up
    y0, y1 = x[:, 1].min(), x[:, 1].max() + 1e-9
    slab = np.minimum(((x[:, 1] - y0) / (y1 - y0) * args.layers).astype(int), args.layers - 1)
    sets = []
    for k in range(args.layers):
        name = "grains.csv" if args.layers == 1 else f"grains-{k}.csv"
        sel = slab == k
        (out / name).write_text("x,y,r\n" + "".join(f"{a:.9f},{b:.9f},{c:.9f}\n" for (a, b), c in zip(x[sel], r[sel])))
        ym = 0.5 * (x[sel, 1].min() + x[sel, 1].max()) if sel.any() else 0.5 * (y0 + y1)
        vx = 0.0 if args.layers == 1 else args.speed * (ym - D / 2) / h
        sets.append(f'  {{generator = "csv", file = "{name}", velocity = [{vx:.4f}, {args.lift}]}},')
    sets = "\n".join(sets)
    free, name, title = "", "case.toml", f"phi = {args.phi}"
    if args.pressure > 0:
        # imposed pressure: the top plate free along y, pressed by P L (N per metre of depth)
        free = f', free = ["y"], load = [0.0, {-args.pressure * L:.6g}]'
        name, title = "case-pressure.toml", f"P = {args.pressure:g} Pa"
    (out / name).write_text(f"""# Plane shear of {len(r)} polydisperse disks (r uniform in [0.8, 1.2] mm, mean d = 2 mm, rho 2500, friction 0.5)
# between two rough plates of {n_plate} fixed disks each (generated by make_case.py; edit that, not this file).
# Periodic along x (L = {L*1e3:.0f} mm, {L/D:.0f} d), no gravity, {"imposed pressure (the top plate free along y)" if args.pressure > 0 else "constant volume"}: the free height between the
# plates' disks h = {h*1e3:.3f} mm ({h/D:.2f} d), mean solid fraction N a / (L h) = {args.phi}; the top plate moves at
# V = {args.speed} m/s{" and, at imposed pressure P = %g Pa, freely along y (its load -P L)" % args.pressure if args.pressure > 0 else ""}. Pressure and shear stress from force_top_*, force_bottom_*: measure.py and README.md.
dim = 2
title = "2D plane shear cell, {title}"
gravity = [0.0, 0.0]
# grains[0...{args.layers - 1}]: the free grains (the settled pack of make_case.py pack in {args.layers} slabs, each at the
# Couette velocity of its middle along x, all moving up at {args.lift} m/s to meet the top plate); then the plates
grains = [
{sets}
  {{generator = "csv", file = "plate-bottom.csv", fixed = true, tag = "bottom"}},
  {{generator = "csv", file = "plate-top.csv", fixed = true, tag = "top", velocity = [{args.speed}, 0.0]{free}}},
]
""" + COMMON.replace("{end}", f"{args.end}"))
    print(f"{len(r)} grains ({dropped} of the pack left out), h = {h*1e3:.3f} mm = {h/D:.2f} d, top plate at y = "
          f"{y_top*1e3:.3f} mm, clearance {c*1e3:.3f} mm")
