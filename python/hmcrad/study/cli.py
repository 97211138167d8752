"""The speed-against-accuracy study of hmcrad (README, "Speed against accuracy (study)").

    scripts/study [--config config/study.toml] [--ci] [--jobs N] [--hmcrad BIN] [--out DIR] [--cache DIR]
    scripts/study --plot-only          # regenerate charts and tables from the existing table (= scripts/plot-study)
    scripts/study targets [ARGS]       # the accuracy targets' rows against the point references:
                                       # scripts/point-study ARGS (its --help lists them)

1. makes (or reuses) the uniform-grid references with `mpirun hmcrad reference`;
2. runs every (scene, criterion, seed) once, single-rank, to the largest budget with --reference: the
   /history of that one run holds the error at every smaller budget (epochs end exactly at 1,2,3,5 x 10^k);
   `jobs` runs at once. Existing run files are reused (delete them, or --force, to redo);
3. writes OUT/study.csv and OUT/study.h5 (one row per run and measured photon count), OUT/summary.csv
   (mean, std, variance per scene, criterion, photons), OUT/stability.csv and OUT/peer.csv;
4. writes charts (PNG + SVG) and generated tables into the charts folder (docs/study).

Errors: relative RMS radiosity error (hmcrad error); `*_corrected` = sqrt(max(0, e^2 - noise^2)) with the
reference's own noise (independent of the run, so E[measured^2] = true^2 + noise^2).
Relative paths (config, out, cache, charts, scenes) are taken from the source tree given by --source
(scripts/study passes its own checkout; `python3 -m hmcrad.study` defaults to the current folder).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tomllib
from pathlib import Path

from .analysis import (history_rows, peer_table, reference_discretisation, reference_levels, reference_noise,
                       stability, summarise)
from .jobs import Job, Runner, build_jobs, make_references, peer_specs
from .log import log
from .plots import plot_all
from .tables import COLUMNS, write_csv, write_h5


def load_config(path: Path) -> dict:
    with open(path, "rb") as f:
        return tomllib.load(f)


def parse_args(argv: list[str] | None, root: Path) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="study", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", default=str(root), help="the hmcrad source tree (config/, build/)")
    ap.add_argument("--config", help="study configuration (default: SOURCE/config/study.toml)")
    ap.add_argument("--ci", action="store_true", help="the reduced study (config/study-ci.toml)")
    ap.add_argument("--jobs", type=int, help="single-rank runs at once (default: config, else cores)")
    ap.add_argument("--hmcrad", help="the program (default: SOURCE/build/release/hmcrad)")
    ap.add_argument("--out", help="output folder (default: config [study] out)")
    ap.add_argument("--cache", help="reference cache (default: config [reference] cache)")
    ap.add_argument("--charts", help="charts folder (default: config [study] charts; '' = none)")
    ap.add_argument("--force", action="store_true", help="redo runs whose files exist")
    ap.add_argument("--plot-only", action="store_true", help="only regenerate charts/tables from OUT/*.csv")
    ap.add_argument("--no-run", action="store_true",
                    help="make no runs: analyse the run files that exist (cells then hold fewer seeds; summary 'runs')")
    return ap.parse_args(argv)


def targets(argv: list[str], root: Path) -> int:
    """`study targets ARGS`: the point study (scripts/point-study), which prints the targets' rows."""
    import runpy
    script = root / "scripts" / "point-study"
    if not script.exists():
        print(f"study: {script}: missing (run scripts/study from an hmcrad checkout)", file=sys.stderr)
        return 2
    sys.argv = [str(script)] + argv
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as e:
        return int(e.code or 0)
    return 0


def main(argv: list[str] | None = None, root: Path | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["targets"]:
        return targets(argv[1:], root or Path.cwd())
    a = parse_args(argv, root or Path.cwd())
    src = Path(a.source).resolve()
    config = Path(a.config) if a.config else src / "config" / ("study-ci.toml" if a.ci else "study.toml")
    if not config.exists():
        print(f"study: {config}: no such study configuration (pass --source DIR or --config FILE)", file=sys.stderr)
        return 2
    cfg = load_config(config)
    st = cfg["study"]
    out = Path(a.out or (src / st["out"]))
    charts = a.charts if a.charts is not None else st.get("charts", "")
    charts = Path(charts if os.path.isabs(charts) else src / charts) if charts else None
    out.mkdir(parents=True, exist_ok=True)
    if a.plot_only:
        if charts:
            plot_all(cfg, out, charts)
        return 0

    t_start = time.time()
    hmcrad = a.hmcrad or str(src / "build" / "release" / "hmcrad")
    scenes = src / "config"
    jobs_n = a.jobs or st.get("jobs", 0) or os.cpu_count()
    cache = Path(a.cache or (src / cfg["reference"]["cache"]))
    refs = make_references(cfg, hmcrad, scenes, cache)
    refs["open-floor"] = "closed-form"
    jobs = build_jobs(cfg, refs, out)
    if a.no_run:
        missing = [j for j in jobs if not j.out.exists()]
        log(f"--no-run: {len(missing)} of {len(jobs)} run files missing, analysing the rest")
        jobs = [j for j in jobs if j.out.exists()]
    else:
        Runner(hmcrad, scenes, jobs_n, a.force).run_all(jobs)
    analyse(cfg, jobs, refs, out)
    log(f"study done in {time.time() - t_start:.0f} s: {out}/study.csv, summary.csv, stability.csv")
    with open(out / "wall.txt", "w") as f:
        f.write(f"{time.time() - t_start:.1f}\n")
    if charts:
        plot_all(cfg, out, charts)
    return 0


def analyse(cfg: dict, jobs: list[Job], refs: dict[str, str], out: Path) -> None:
    """The tidy table, its summary, the references' discretisation, stability and the peer table."""
    budgets = list(cfg["study"]["budgets"])
    of = cfg.get("open_floor", {})
    noise = {sc: reference_noise(p) for sc, p in refs.items()}
    rows, uniform_rows, peer_rows = [], [], []
    for j in jobs:
        hr = history_rows(j.out, j.scene, j.label, j.seed, noise[j.scene])
        {"study": rows, "open": rows, "uniform": uniform_rows, "peer": peer_rows}[j.kind].extend(hr)
    all_rows = rows + uniform_rows
    write_csv(out / "study.csv", all_rows, COLUMNS)
    write_h5(out / "study.h5", all_rows)
    summary = summarise(all_rows, set(budgets) | {int(of.get("photons", 0))})
    write_csv(out / "summary.csv", summary)
    if peer_rows:
        write_csv(out / "peer-history.csv", peer_rows, COLUMNS)

    # references: discretisation from nested block means of the reference itself
    ref_rows = []
    for scene, p in refs.items():
        if p == "closed-form":
            continue
        levels, D = reference_levels(p)
        ref_rows.extend(reference_discretisation(scene, p, levels, D, noise[scene]))
    if ref_rows:
        write_csv(out / "references.csv", ref_rows)

    write_csv(out / "stability.csv", stability(jobs, refs))
    if peer_rows:
        write_csv(out / "peer.csv", peer_table(peer_specs(cfg), peer_rows))
