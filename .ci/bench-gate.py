#!/usr/bin/env python3
"""Gate the deterministic targets of the benchmark harness (`cargo run --release -p raystep-bench`) that main has reached.

Timings are not gated: the CI machine is shared and noisy, and issue 6 asks for ratios from one
run, reported in docs/PERFORMANCE.md. What does not depend on the machine's load is gated here:
- the terrain's ray counts at -r 0 and -r 10 are equal (nothing is traced for effects the scene
  does not call for);
- geometry + BVH take at most 100 bytes per triangle;
- raystep and Embree 3 traced the same terrain rays (when the Embree rows are there): the same
  primary hits within 0.1 %, and the blocked shadow rays as explained below.

Blocked shadow rays. Embree works in float: a shadow ray's origin (a hit point on the surface)
rounded to float lies up to a few 1e-6 under the rounded surface, and a grazing ray then crosses
that surface beyond the tracer's t_min = 1e-5 and counts as blocked. Compared ray by ray (terrain
grids 30 to 708 vertices a side, widths 160 to 1920), every disagreement was such a ray: Embree
blocked, raystep not, Embree's nearest hit within 1e-2 of the origin; raystep never blocked a ray
Embree let through. Their number follows the shadow rays cast (0.3-0.5 % of them at every size),
not the blocked ones, which depend on the mesh (41 of 82,195 at grid 30, where Embree had 362;
5,365 of 73,029 at grid 708): a tolerance on the blocked count fails on coarse meshes. So:
- raystep <= Embree + 0.1 % of the shadow rays: raystep blocking more (self-shadowing, a t_min or
  t_max slip) fails;
- Embree - raystep <= 1 % of the shadow rays: raystep losing blockers (a traversal that drops a
  node, a triangle test that leaks) beyond Embree's float self-hits fails.
The shadow rays are read from the terrain's rays row (M rays to two decimals; the largest count
the printed value can stand for is taken).

usage: bench-gate.py BENCH_OUTPUT
"""
import re
import sys

text = open(sys.argv[1]).read()
failures = []

# The rows of the markdown table at the end of the output.
m = re.search(r"^\| [^|]*ray counts at -r 0 and -r 10 \| (\d+) / (\d+)", text, re.M)
if not m:
    failures.append("no ray-count row in the bench output")
elif m.group(1) != m.group(2):
    failures.append(f"ray counts differ at -r 0 and -r 10: {m.group(1)} vs {m.group(2)}")

m = re.search(r"^\| [^|]*bytes per triangle[^|]*\| ([0-9.]+)", text, re.M)
if not m:
    failures.append("no bytes-per-triangle row in the bench output")
elif float(m.group(1)) > 100:
    failures.append(f"{m.group(1)} bytes per triangle (target <= 100)")

m = re.search(r"^\| [^|]*primary hits, blocked shadow rays[^|]*\| (\d+) / (\d+), (\d+) / (\d+)", text, re.M)
rays = re.search(r"^\| terrain: rays \(primary \+ shadow\) \| ([0-9.]+) M \+ ([0-9.]+) M", text, re.M)
if m and not rays:
    failures.append("no terrain rays row in the bench output (the shadow rays cast)")
elif m:
    hr, he, br, be = map(int, m.groups())
    shadow = (float(rays.group(2)) + 0.005) * 1e6
    if abs(hr - he) > 0.001 * max(hr, 1):
        failures.append(f"primary hits differ between raystep and Embree: {hr} vs {he}")
    if br - be > 0.001 * shadow:
        failures.append(
            f"raystep blocks more shadow rays than Embree: {br} vs {be} "
            f"(at most {0.001 * shadow:.0f} more, 0.1 % of {shadow:.0f} shadow rays)"
        )
    if be - br > 0.01 * shadow:
        failures.append(
            f"raystep blocks fewer shadow rays than Embree: {br} vs {be} "
            f"(Embree's float self-hits account for at most {0.01 * shadow:.0f}, 1 % of {shadow:.0f} shadow rays)"
        )
elif re.search(r"^\| terrain: Embree 3 \| skipped", text, re.M):
    print("bench gate: note: Embree 3 was not installed; the same-rays comparison was skipped")
else:
    failures.append("no Embree row in the bench output (run without --no-embree)")

for f in failures:
    print(f"bench gate: FAIL: {f}")
if failures:
    sys.exit(1)
print("bench gate: ok (equal ray counts at -r 0 / -r 10, <= 100 bytes per triangle, same rays as Embree)")
