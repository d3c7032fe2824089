#!/usr/bin/env python3
"""Reads ref-compare's output and the baseline of scenes that main already renders at parity.
Fails if a baseline scene fails now (a regression) or if a scene is missing from the output;
reports scenes not yet at parity without failing."""
import sys

out, baseline = sys.argv[1], sys.argv[2]
status = {}
summary = ''
for line in open(out):
    parts = line.split()
    if len(parts) >= 2 and parts[0] in ('ok', 'FAIL'):
        status[parts[1].rstrip(':')] = parts[0]
    if line.startswith('reference parity'):
        summary = line.strip()
expected = [l.strip() for l in open(baseline) if l.strip() and not l.startswith('#')]
regressions = [s for s in expected if status.get(s) != 'ok']
pending = sorted(s for s, v in status.items() if v != 'ok' and s not in expected)
newly = sorted(s for s, v in status.items() if v == 'ok' and s not in expected)
print(summary)
if pending:
    print('not yet at parity (reported, not failed):', ', '.join(pending))
if newly:
    print('now at parity but not in the baseline (add them):', ', '.join(newly))
if regressions:
    print('PARITY REGRESSION:', ', '.join(regressions))
    sys.exit(1)
if len(status) == 0:
    print('error: no scenes were compared')
    sys.exit(1)
print(f'parity gate ok: {len(expected)} baseline scenes pass')
