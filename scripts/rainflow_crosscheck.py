#!/usr/bin/env python3
"""Cross-check `servotest rainflow` against the PyPI `rainflow` package
(an independent ASTM E1049-85 implementation). Not run in CI: it needs
`pip install rainflow` and a built `servotest`.

For several fixed seeds, a 1000-point random history (uniform steps,
numpy-free: Python's `random` with the seed) is written to a CSV file and
counted by both. The cycles (range, mean, count) must match exactly as
multisets, and the range histogram with --bin-width 1 must match
`rainflow.count_cycles(binsize=1)`.

    python3 scripts/rainflow_crosscheck.py [path/to/servotest]
"""

import collections
import csv
import json
import random
import subprocess
import sys
import tempfile

import rainflow  # pip install rainflow

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/servotest"
failures = 0
for seed in range(1, 11):
    rnd = random.Random(seed)
    x, h = 0.0, []
    for _ in range(1000):
        x += rnd.uniform(-1.0, 1.0)
        h.append(round(x, 6))
    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
        w = csv.writer(f)
        w.writerow(["i", "load"])
        for i, v in enumerate(h):
            w.writerow([i, repr(v)])
        path = f.name
    ours = json.loads(
        subprocess.check_output([exe, "rainflow", path, "--column", "load", "--json"])
    )["cycles"]
    key = lambda r, m, c: (round(r, 9), round(m, 9), c)
    a = collections.Counter(key(c["range"], c["mean"], c["count"]) for c in ours)
    b = collections.Counter(key(r, m, c) for r, m, c, _, _ in rainflow.extract_cycles(h))
    binned = json.loads(
        subprocess.check_output(
            [exe, "rainflow", path, "--column", "load", "--json", "--bin-width", "1"]
        )
    )["cycles"]
    hist = collections.Counter()
    for c in binned:
        hist[round(c["range"], 9)] += c["count"]
    ref = {round(r, 9): n for r, n in rainflow.count_cycles(h, binsize=1.0) if n}
    ok = a == b and dict(hist) == ref
    failures += not ok
    print(f"seed {seed}: {len(ours)} cycles, {'match' if ok else 'DIFFER'}")
sys.exit(1 if failures else 0)
