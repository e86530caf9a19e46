#!/usr/bin/env bash
# `grainflow restart DIR --set coupling.porosity=pcm` (or the predictor-corrector) with grains wider than their
# elements at the checkpoint is refused at load (issue 2): exit 1, the message `grainflow check` gives the case
# with that --set at t = 0 (the grain is fixed: the same d / h, d, h and count), and every file in DIR (log.txt,
# case.toml, monitors.csv, the .pvd, checkpoint.bin) byte for byte as before. Then the restart without the --set
# (OCM all along) runs. Before, the restart stepped and was refused in its first step, having written to log.txt.
set -euo pipefail
exe="$1"; top="$(mktemp -d)"; case_dir="$top/case"; out="$top/out"
mkdir -p "$case_dir"
cat > "$case_dir/box.geo" <<'EOF'
h = 0.004;
Point(1) = {0, 0, 0, h}; Point(2) = {0.02, 0, 0, h}; Point(3) = {0.02, 0.04, 0, h}; Point(4) = {0, 0.04, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("walls") = {2, 3, 4};
Physical Surface("fluid") = {1};
EOF
cat > "$case_dir/case.toml" <<'EOF'
dim = 2
[time]
dt = 2e-3
end = 0.004
[output]
interval = 0.002
checkpoint_interval = 0.004
[[grains]]
generator = "single"
position = [0.005, 0.03]
radius = 5e-4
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
EOF
"$exe" run "$case_dir/case.toml" -o "$out" -q
cp -a "$out" "$top/before"
for set in coupling.porosity=pcm coupling.scheme=predictor_corrector; do
  rc=0; "$exe" check "$case_dir/case.toml" -q --set "$set" 2> "$top/check.err" || rc=$?
  [ "$rc" -eq 1 ] || { echo "check --set $set: exit $rc, expected 1"; exit 1; }
  rc=0; "$exe" restart "$out" -q --set "$set" --set time.end=0.01 2> "$top/restart.err" || rc=$?
  [ "$rc" -eq 1 ] || { echo "restart --set $set: exit $rc, expected 1"; cat "$top/restart.err"; exit 1; }
  python3 - "$top/check.err" "$top/restart.err" "$case_dir" "$out" <<'PY'
import sys
check, restart, case_dir, out = open(sys.argv[1]).read(), open(sys.argv[2]).read(), sys.argv[3], sys.argv[4]
line = [l for l in check.splitlines() if l.startswith("grainflow: error: ")]
assert len(line) == 1, check
expected = line[0].replace(case_dir + "/case.toml:", out + "/case.toml:", 1)
expected = expected.replace("at t = 0 s (before step 1): ", "at t = 0.004 s (the restart's checkpoint, before step 3): ", 1)
assert expected.endswith(")"), expected
expected = expected[:-1] + ("; the restart wrote nothing in " + out + ": `grainflow restart " + out +
                            "` without this --set continues with the case of its checkpoint (" + out + "/case.toml))")
got = [l for l in restart.splitlines() if l.startswith("grainflow: error: ")]
assert got == [expected], "\nexpected: " + expected + "\ngot:      " + restart
print("refused at load as check refuses it:", got[0][:160], "...")
PY
  diff -r "$top/before" "$out" || { echo "restart --set $set changed $out"; exit 1; }
done
"$exe" restart "$out" -q --set time.end=0.01  # OCM all along: runs
python3 - "$out" <<'PY'
import csv, os, sys
rows = list(csv.reader(open(os.path.join(sys.argv[1], "monitors.csv"))))
assert abs(float(rows[-1][0]) - 0.01) < 1e-12, rows[-1][0]
print("the restart without the --set ran to t =", rows[-1][0])
PY
rm -rf "$top"
