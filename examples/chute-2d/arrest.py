#!/usr/bin/env python3
"""Did a chute layer stop? The state of each run at its end (README.md, "Arrest angles at rest_tolerance 0.01").

    python3 arrest.py OUT_DIR [OUT_DIR ...] [--window 1] [--json]

For each run: the mean velocity along the slope of the free grains over the last --window seconds of
its output (creep.py's displacement, each grain followed by its body id, minimum image between outputs),
the kinetic energy at the end and its largest value over that window, the thickness H of the layer in the
last output (where the solid fraction in strips of d/4 falls below half its median above the base, as in
measure.py; the base's fixed disks left out) and the mean solver sweeps per step of the whole run. The
state: "stopped" when |mean velocity| < 1e-4 m/s, "flowing" when it is above 1e-2 m/s, else "creeping"
(in the runs of README.md the stopped ones are below 2e-6 m/s and the flowing ones above 2e-2 m/s: the
thresholds sit in an empty gap). A layer that has stopped may slip again later (the 23 d layer at
16.25 degrees): the run's length is part of the answer.
"""
import argparse
import json
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from creep import monitors, outputs, window  # noqa: E402
from measure import D, Y_BASE, read_vtp, strip_areas  # noqa: E402


def thickness(path, L):
    a = read_vtp(path)
    free = a["fixed"][:, 0] == 0
    dy = D / 4
    edges = np.arange(0.0, 0.1 + dy, dy)
    phi = strip_areas(a["Points"][free, 1], a["radius"][free, 0], edges).sum(axis=0) / (L * dy)
    y = 0.5 * (edges[:-1] + edges[1:])
    inside = (y > Y_BASE + D) & (phi > 0.5 * phi.max())
    phi_bulk = float(np.median(phi[inside]))
    above = np.nonzero((phi < 0.5 * phi_bulk) & (y > Y_BASE + D))[0]
    return float((y[above[0]] - 0.5 * dy - Y_BASE) / D), phi_bulk


def state(out_dir, span, L):
    outs = outputs(out_dir)
    t_end = outs[-1][0]
    w = window(out_dir, t_end - span, t_end, L, [-1, 1e9])
    m = monitors(out_dir)
    H, phi = thickness(outs[-1][1], L)
    u = w["mean_u"]
    return dict(dir=str(out_dir), t_end=t_end, window=[w["t0"], w["t1"]], mean_u=u,
                state="stopped" if abs(u) < 1e-4 else ("flowing" if u > 1e-2 else "creeping"),
                ke_end=float(m["kinetic_energy"][-1]), ke_max_window=w["ke_max"], H_d=H, phi=phi,
                sweeps_per_step=float(m["solver_iterations"].mean()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="+")
    ap.add_argument("--window", type=float, default=1.0, help="the last seconds of output averaged over")
    ap.add_argument("--length", type=float, default=0.08, help="period L [m]")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = [state(d, args.window, args.length) for d in args.out_dir]
    if args.json:
        print(json.dumps(res, indent=1))
        return
    for r in res:
        print(f"{r['dir']}: {r['state']} at {r['t_end']:g} s: mean u {r['mean_u']:.2e} m/s over "
              f"[{r['window'][0]:g}, {r['window'][1]:g}] s; KE {r['ke_end']:.1e} J/m at the end, at most "
              f"{r['ke_max_window']:.1e}; H {r['H_d']:.1f} d (phi {r['phi']:.3f}); {r['sweeps_per_step']:.0f} sweeps/step")


if __name__ == "__main__":
    main()
