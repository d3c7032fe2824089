#!/usr/bin/env python3
"""Checks raystep against the corpus verdicts of ../shared/corpus/INDEX.tsv:
- `parses`: `raystep check` succeeds; if the INDEX says a texture file is not included, it must
  instead fail with one FILE:LINE:COL line naming that texture;
- `extension: ...`: `raystep check` fails with one FILE:LINE:COL line saying 'unsupported extension'
  (for `objfile`, which raystep supports, the error names the missing OBJ file instead);
- nothing ever exits by panic (status 101 or 'panicked' on stderr), and every scene that checks
  also renders (small, depth 2) without error."""
import os, re, subprocess, sys, tempfile

bin_, corpus = sys.argv[1], sys.argv[2]
rows = [l.rstrip('\n').split('\t') for l in open(os.path.join(corpus, 'INDEX.tsv'))][1:]
loc = re.compile(r'^.+:\d+:\d+: ')
# Extension keywords of other courses that raystep implements itself.
SUPPORTED = {'objfile'}
failures, n = [], 0
out_dir = tempfile.mkdtemp()

def run(args):
    p = subprocess.run([bin_] + args, capture_output=True, text=True, timeout=300)
    if p.returncode == 101 or 'panicked' in p.stderr:
        failures.append(f'PANIC: {" ".join(args)}: {p.stderr.strip()}')
    return p

for row in rows:
    if len(row) < 6:
        continue
    name, expected = row[0], row[5]
    path = os.path.join(corpus, name)
    n += 1
    p = run(['check', path])
    err = p.stderr.strip()
    lines = err.splitlines()
    kws = expected.split(':', 1)[1].split() if expected.startswith('extension') else []
    if kws and all(k in SUPPORTED for k in kws):
        # An extension raystep implements (docs/extensions.md); the corpus does not ship the model
        # files it names, so the scene must fail with one clear located line naming the file.
        ok = p.returncode != 0 and len(lines) == 1 and 'cannot load OBJ file' in err and loc.match(err.removeprefix('error: '))
        verdict = 'ok  ' if ok else 'FAIL'
        if not ok:
            failures.append(f'{name}: expected a missing-OBJ error, got status {p.returncode}: {err}')
    elif expected.startswith('extension'):
        ok = p.returncode != 0 and len(lines) == 1 and 'unsupported extension' in err and loc.match(err.removeprefix('error: '))
        verdict = 'ok  ' if ok else 'FAIL'
        if not ok:
            failures.append(f'{name}: expected an unsupported-extension error, got status {p.returncode}: {err}')
    elif 'texture file not included' in expected:
        tex = expected.split(':', 1)[1].strip().split(',')
        ok = p.returncode != 0 and len(lines) == 1 and any(t in err for t in tex) and loc.match(err.removeprefix('error: '))
        verdict = 'ok  ' if ok else 'FAIL'
        if not ok:
            failures.append(f'{name}: expected a missing-texture error naming {tex}, got status {p.returncode}: {err}')
    else:
        ok = p.returncode == 0
        if ok:
            r = run(['render', path, os.path.join(out_dir, name + '.png'), '-w', '64', '-r', '2'])
            ok = r.returncode == 0
            if not ok:
                failures.append(f'{name}: checks but does not render: {r.stderr.strip()}')
        else:
            failures.append(f'{name}: expected to parse, got: {err}')
        verdict = 'ok  ' if ok else 'FAIL'
    print(f'{verdict} {name}: {expected} -> {err.splitlines()[0] if err else "ok"}')

print(f'corpus: {n - len(failures)}/{n} verdicts hold')
if failures:
    print('\n'.join(failures))
    sys.exit(1)
