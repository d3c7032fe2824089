#!/usr/bin/env python3
"""Gate the deterministic targets of `raystep bench` (issue 6) that main has reached.

Timings are not gated: the CI machine is shared and noisy, and issue 6 asks for ratios from one
run, reported in docs/PERFORMANCE.md. What does not depend on the machine's load is gated here:
- the terrain's ray counts at -r 0 and -r 10 are equal (nothing is traced for effects the scene
  does not call for);
- geometry + BVH take at most 100 bytes per triangle;
- raystep and Embree 3 traced the same terrain rays (when the Embree rows are there): the same
  primary hits within 0.1 % and blocked shadow rays within 10 % (Embree works in float, so a few
  shadow rays start just below the rounded surface and hit it).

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
if m:
    hr, he, br, be = map(int, m.groups())
    if abs(hr - he) > 0.001 * max(hr, 1):
        failures.append(f"primary hits differ between raystep and Embree: {hr} vs {he}")
    if abs(br - be) > 0.1 * max(br, 1):
        failures.append(f"blocked shadow rays differ between raystep and Embree: {br} vs {be}")
elif re.search(r"^\| terrain: Embree 3 \| skipped", text, re.M):
    print("bench gate: note: Embree 3 was not installed; the same-rays comparison was skipped")
else:
    failures.append("no Embree row in the bench output (run without --no-embree)")

for f in failures:
    print(f"bench gate: FAIL: {f}")
if failures:
    sys.exit(1)
print("bench gate: ok (equal ray counts at -r 0 / -r 10, <= 100 bytes per triangle, same rays as Embree)")
