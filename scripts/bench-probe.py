#!/usr/bin/env python3
"""Speed of hmcrad.Result.probe on many points, against `hmcrad probe` on the same points in the same
run (the baseline). Prints points per second of each and their ratio; checks they agree.

    scripts/bench-probe.py [--points N] [--photons P] [RESULT.h5]

Without RESULT.h5 it runs scene1 with P photons (default 10^6) into a temporary folder first."""
import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))
import hmcrad  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result", nargs="?")
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--photons", type=int, default=1_000_000)
    ap.add_argument("--hmcrad", default=str(ROOT / "build" / "release" / "hmcrad"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(a.result) if a.result else Path(tmp) / "scene1.h5"
        if not a.result:
            subprocess.run([a.hmcrad, "run", str(ROOT / "config" / "scene1.toml"), "--photons", str(a.photons),
                            "--out", str(path), "-q"], check=True)
        r = hmcrad.Result(path)
        rng = np.random.default_rng(1)
        p = rng.integers(0, len(r.patches), a.points)
        s, t = rng.uniform(0, 1, a.points), rng.uniform(0, 1, a.points)
        fold = (r.patches.kind[p] == hmcrad.result.TRIANGLE) & (s + t > 1)
        pts = r.patches.point(p, np.where(fold, 1 - s, s), np.where(fold, 1 - t, t))
        csv = Path(tmp) / "points.csv"
        np.savetxt(csv, pts, delimiter=",", header="x,y,z", comments="", fmt="%.17g")
        t0 = time.perf_counter()
        pr = r.probe(pts)
        t_py = time.perf_counter() - t0
        t0 = time.perf_counter()
        out = subprocess.run([a.hmcrad, "probe", str(path), "--points", str(csv)], capture_output=True, text=True,
                             check=True).stdout
        t_cli = time.perf_counter() - t0
        prog = np.loadtxt(out.splitlines()[1:], delimiter=",", usecols=(4, 5, 6))
        agree = np.allclose(pr.irradiance, prog, rtol=1e-12, atol=0)
        print(f"{len(r.leaves)} leaves, {len(r.patches)} patches, {a.points} points")
        print(f"Result.probe   {t_py:8.2f} s  {a.points / t_py:12.0f} points/s")
        print(f"hmcrad probe   {t_cli:8.2f} s  {a.points / t_cli:12.0f} points/s (CSV in and out included)")
        print(f"ratio (hmcrad probe time / Result.probe time): {t_cli / t_py:.2f}; values agree: {agree}")
        return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
