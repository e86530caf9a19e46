#!/usr/bin/env python3
"""Stresses, profiles and the mu(I), phi(I) point of a 2D plane shear cell run (examples/shear-cell-2d).

    python3 measure.py OUT_DIR[@FROM] [OUT_DIR[@FROM] ...] [--from 1] [--blocks 4] [--json]

Stresses from the plates' forces in monitors.csv (the free grains' force on each fixed set, the mean
over each step, so the mean of the rows over the window is the exact time average of the impulses),
per metre of depth over the period L: on the top plate (moving at +V) the grains push up and hold it
back, so P_top = F_top_y / L, tau_top = -F_top_x / L; on the bottom plate P_bot = -F_bot_y / L,
tau_bot = F_bot_x / L. In a steady state with no gravity both plates carry the same stresses (the
layer's momentum balance), checked as the means of F_top + F_bot relative to the forces. mu = tau / P
with the two plates' means. Error bars: the standard error of the means of --blocks equal blocks of
the window.

Profiles from every grains_*.vtp of the window, in strips of height d/4 between the plates' disks
(each disk's area split exactly between the strips it crosses): the solid fraction phi(y) and the
area-weighted velocity u(y) along x. The bulk is the gap 5 d (--margin; chute-2d's bulk is 5 d from
its base and surface) from either plate's disks (their tops at y = d/2 and Y_top - d/2); there the
shear rate gamma_dot is the slope of u(y) (least squares over the bulk strips, weighted by their
area), the rms deviation of u from that line is given in m/s, and phi_bulk is the mean over the bulk
strips. I = gamma_dot d / sqrt(P / rho_s), d = 2 mm (the mean diameter, as in
examples/chute-2d/measure.py). Compared with examples/chute-2d's fits on its base of
fixed disks: mu = 0.290 + 0.983 I, phi = 0.805 - 0.287 I over I = 0.077-0.203 (its README, session 14),
and its saturating fit over 18-28 degrees (old base, I = 0.046-0.265), mu = 0.257 + 0.803 I / (0.50 + I).
"""
import argparse
import base64
import json
import math
import pathlib
import re

import numpy as np

RHO_S = 2500.0   # the built-in "grain" material [kg/m^3]
D = 2.0e-3       # mean diameter (r uniform in [0.8, 1.2] mm)
CHUTE_MU = (0.290, 0.983)    # examples/chute-2d README: mu = a + b I over 20-26 degrees
CHUTE_PHI = (0.805, -0.287)  # phi = a + b I
CHUTE_JOP = (0.257, 1.06, 0.50)  # its saturating fit over 18-28 degrees (old base): mu_s + (mu_2 - mu_s) I / (I_0 + I)
BULK_MARGIN = 5 * D      # as examples/chute-2d: its bulk is 5 d from the base and the surface


def read_vtp(path):
    """Arrays of a grainflow grains_*.vtp (inline base64, UInt64 headers)."""
    text = pathlib.Path(path).read_text()
    arrays = {}
    for m in re.finditer(r'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? format="binary">\s*([^<]*)<',
                         text):
        raw = base64.b64decode(m.group(4).strip())
        nbytes = int(np.frombuffer(raw[:8], dtype="<u8")[0])
        dtype = {"Float64": "<f8", "Float32": "<f4", "Int32": "<i4", "Int64": "<i8"}[m.group(1)]
        arrays[m.group(2)] = np.frombuffer(raw[8:8 + nbytes], dtype=dtype).reshape(-1, int(m.group(3) or 1))
    return arrays


def frames(out_dir, t_from):
    """(t, free centres, free velocities, free radii, fixed centres) of each output from t_from on."""
    pvd = pathlib.Path(out_dir) / "grains.pvd"
    for m in re.finditer(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd.read_text()):
        t = float(m.group(1))
        if t >= t_from - 1e-9:
            a = read_vtp(pvd.parent / m.group(2))
            fixed = a["fixed"][:, 0] != 0
            yield t, a["Points"][~fixed, :2], a["velocity"][~fixed, :2], a["radius"][~fixed, 0], a["Points"][fixed, :2]


def strip_areas(yc, r, edges):
    """Area of each disk (centre height yc, radius r) within each strip [edges[k], edges[k+1]]."""
    s = np.clip((edges[None, :] - yc[:, None]) / r[:, None], -1.0, 1.0)
    F = r[:, None] ** 2 * (np.arcsin(s) + s * np.sqrt(1.0 - s * s))
    return np.diff(F, axis=1)


def monitors(out_dir):
    path = pathlib.Path(out_dir) / "monitors.csv"
    names = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, k] for k, n in enumerate(names)}


def block_mean(values, blocks):
    """Mean and the standard error of the means of equal blocks."""
    parts = np.array_split(values, blocks)
    means = np.array([p.mean() for p in parts])
    return values.mean(), means.std(ddof=1) / math.sqrt(blocks)


def measure(out_dir, t_from, blocks, margin=BULK_MARGIN):
    mon = monitors(out_dir)
    w = mon["time"] > t_from + 1e-9
    res = {"dir": str(out_dir), "from": t_from, "to": float(mon["time"][w][-1]), "margin": margin / D}
    res["substeps_max"] = int(mon["substeps"][w].max())
    res["halvings"] = int(mon["halvings"][w].sum())
    res["unconverged_steps"] = int((mon["converged"][w] == 0).sum())
    res["iterations_mean"] = float(mon["solver_iterations"][w].mean())

    # profiles first: L and the plates' heights from the fixed disks
    # (at imposed pressure the top plate moves along y: the strips reach 2 d above its first height,
    # the profile is cut at its lowest height of the window, the gap is its mean)
    n = 0
    area = mom = None
    y_tops = []
    for t, x, v, r, xf in frames(out_dir, t_from):
        if area is None:
            L = len(xf) // 2 * D          # two plates of L / d touching disks of diameter d
            edges = np.arange(D / 2, xf[:, 1].max() + 1.5 * D + 1e-12, D / 4)
            area = np.zeros(len(edges) - 1)
            mom = np.zeros_like(area)
            area_gap = 0.0
        y_tops.append(xf[:, 1].max())
        a = strip_areas(x[:, 1], r, edges)
        # the grains' area below this frame's top plate disks (the strips that end below them)
        area_gap += a.sum(axis=0)[edges[1:] <= y_tops[-1] - D / 2 + 1e-12].sum()
        area += a.sum(axis=0)
        mom += (a * v[:, 0:1]).sum(axis=0)
        n += 1
    if n == 0:
        raise SystemExit(f"{out_dir}: no output from t = {t_from}")
    y_top = float(np.mean(y_tops))
    res["gap_free_std"] = float(np.std(y_tops))
    cut = edges <= min(y_tops) - D / 2 + 1e-12
    edges = edges[cut]
    area, mom = area[: len(edges) - 1], mom[: len(edges) - 1]
    yc = 0.5 * (edges[1:] + edges[:-1])
    dy = edges[1] - edges[0]
    phi = area / (n * L * dy)
    u = np.where(area > 0, mom / np.maximum(area, 1e-300), 0.0)
    bulk = (yc > D / 2 + margin) & (yc < min(y_tops) - D / 2 - margin)
    wts = area[bulk]
    A = np.vstack([np.ones(bulk.sum()), yc[bulk]]).T
    sw = np.sqrt(wts)
    coef, *_ = np.linalg.lstsq(A * sw[:, None], u[bulk] * sw, rcond=None)
    gamma = coef[1]
    res["L"] = L
    res["gap_free"] = y_top - D        # between the plates' disks
    res["frames"] = n
    res["gamma_dot"] = float(gamma)
    res["phi_bulk"] = float(phi[bulk].mean())
    res["phi_bulk_std"] = float(phi[bulk].std())
    res["phi_gap"] = float(area_gap / (n * L * (y_top - D)))
    res["u_bottom_layer"] = float(u[(yc > D / 2) & (yc < D)].mean())
    y_low = min(y_tops)  # the top plate's lowest height (its height at constant volume)
    res["u_top_layer"] = float(u[(yc < y_low - D / 2) & (yc > y_low - D)].mean())
    res["profile"] = {"y": yc.tolist(), "phi": phi.tolist(), "u": u.tolist()}

    fty, ftx = mon["force_top_y"][w], mon["force_top_x"][w]
    fby, fbx = mon["force_bottom_y"][w], mon["force_bottom_x"][w]
    P_top, eP_top = block_mean(fty / L, blocks)
    P_bot, eP_bot = block_mean(-fby / L, blocks)
    t_top, et_top = block_mean(-ftx / L, blocks)
    t_bot, et_bot = block_mean(fbx / L, blocks)
    sx, esx = block_mean((ftx + fbx) / L, blocks)
    sy, esy = block_mean((fty + fby) / L, blocks)
    P, eP = block_mean(0.5 * (fty - fby) / L, blocks)
    tau, etau = block_mean(0.5 * (fbx - ftx) / L, blocks)
    mu_series = np.array([(0.5 * (fbx - ftx))[b].mean() / (0.5 * (fty - fby))[b].mean()
                          for b in np.array_split(np.arange(len(ftx)), blocks)])
    res.update(P_top=P_top, P_bot=P_bot, tau_top=t_top, tau_bot=t_bot, P=P, P_err=eP, tau=tau, tau_err=etau,
               sum_x=sx, sum_x_err=esx, sum_y=sy, sum_y_err=esy)
    res["mu"] = tau / P
    res["mu_err"] = float(mu_series.std(ddof=1) / math.sqrt(blocks))
    I = gamma * D / math.sqrt(P / RHO_S)
    res["I"] = float(I)
    res["I_err"] = float(0.5 * I * eP / P)    # from P only (gamma_dot's from the profile is smaller)
    # the linear profile: rms deviation over the bulk relative to the plates' relative velocity
    fit = A @ coef
    res["u_rms_dev"] = float(np.sqrt(np.average((u[bulk] - fit) ** 2, weights=wts)))
    res["mu_chute"] = CHUTE_MU[0] + CHUTE_MU[1] * I
    res["phi_chute"] = CHUTE_PHI[0] + CHUTE_PHI[1] * I
    res["mu_chute_jop"] = CHUTE_JOP[0] + (CHUTE_JOP[1] - CHUTE_JOP[0]) * I / (CHUTE_JOP[2] + I)
    res["I_chute_from_mu"] = (res["mu"] - CHUTE_MU[0]) / CHUTE_MU[1]
    res["I_chute_from_phi"] = (res["phi_bulk"] - CHUTE_PHI[0]) / CHUTE_PHI[1]
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", help="output directories, each optionally DIR@FROM")
    ap.add_argument("--from", dest="t_from", type=float, default=1.0, help="start of the steady window [s]")
    ap.add_argument("--blocks", type=int, default=4, help="blocks of the window for the error bars")
    ap.add_argument("--margin", type=float, default=5.0, help="the bulk: this many d from either plate's disks")
    ap.add_argument("--json", action="store_true", help="print everything as JSON (profiles included)")
    args = ap.parse_args()
    results = []
    for spec in args.dirs:
        d, _, f = spec.partition("@")
        results.append(measure(d, float(f) if f else args.t_from, args.blocks, args.margin * D))
    if args.json:
        print(json.dumps(results, indent=1))
        return
    for r in results:
        print(f"{r['dir']}: window [{r['from']:g}, {r['to']:g}] s, {r['frames']} frames, gap {r['gap_free'] / D:.2f} d (std {r['gap_free_std'] / D:.3f} d), "
              f"bulk {r['margin']:g} d from the plates, "
              f"substeps <= {r['substeps_max']}, halvings {r['halvings']}, unconverged steps {r['unconverged_steps']}, "
              f"{r['iterations_mean']:.0f} sweeps/step")
        print(f"  P_top {r['P_top']:.2f} P_bot {r['P_bot']:.2f} Pa (P {r['P']:.2f} +- {r['P_err']:.2f}); tau_top "
              f"{r['tau_top']:.2f} tau_bot {r['tau_bot']:.2f} Pa (tau {r['tau']:.2f} +- {r['tau_err']:.2f}); "
              f"sum x {r['sum_x']:.3f} +- {r['sum_x_err']:.3f}, sum y {r['sum_y']:.3f} +- {r['sum_y_err']:.3f} Pa")
        print(f"  gamma_dot {r['gamma_dot']:.3f} 1/s, rms dev of u from linear {r['u_rms_dev']:.4f} m/s, u next to the "
              f"plates {r['u_bottom_layer']:.3f} / {r['u_top_layer']:.3f} m/s, phi_bulk {r['phi_bulk']:.4f} "
              f"(std {r['phi_bulk_std']:.4f}), phi over the gap {r['phi_gap']:.4f}")
        print(f"  I {r['I']:.4f} +- {r['I_err']:.4f}, mu {r['mu']:.4f} +- {r['mu_err']:.4f}; chute at this I: mu "
              f"{r['mu_chute']:.4f} (diff {r['mu'] - r['mu_chute']:+.4f}), phi {r['phi_chute']:.4f} "
              f"(diff {r['phi_bulk'] - r['phi_chute']:+.4f}); chute's I at this mu {r['I_chute_from_mu']:.4f}, "
              f"at this phi {r['I_chute_from_phi']:.4f}; its saturating fit at this I {r['mu_chute_jop']:.4f} "
              f"(diff {r['mu'] - r['mu_chute_jop']:+.4f})")


if __name__ == "__main__":
    main()
