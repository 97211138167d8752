"""The study's runs: typed jobs built from the study configuration, the references they measure against,
and a runner that executes them on a pool of single-rank processes."""
from __future__ import annotations

import os
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from ..result import FORMAT_VERSION, file_format_version
from .log import log

# What a job is for: the study proper (scene1/scene2 criteria), the a-priori grids, open-floor against
# its closed form, and the peer comparison read at the peer's times.
Kind = Literal["study", "uniform", "open", "peer"]


@dataclass(frozen=True)
class Job:
    """One single-rank `hmcrad run` to the job's largest budget; its /history holds every smaller one."""
    scene: str
    label: str             # the criterion as tables show it ("count", "uniform-d5", "peer-scene-default")
    method: str            # --method; "" = the scene file's own [run] method
    seed: int
    photons: int
    reference: str         # a reference file or "closed-form"
    out: Path
    kind: Kind
    cost: float            # relative run time, to start the longest first
    grid_depth: Optional[int] = None
    min_depth: Optional[int] = None

    def command(self, hmcrad: str, scenes: Path) -> list[str]:
        cmd = [hmcrad, "run", str(scenes / f"{self.scene}.toml")]
        if self.method:
            cmd += ["--method", self.method]
        cmd += ["--photons", str(self.photons), "--seed", str(self.seed), "--reference", self.reference,
                "--out", str(self.out), "--force", "-q"]
        if self.grid_depth is not None:
            cmd += ["--grid-depth", str(self.grid_depth)]
        if self.min_depth is not None:
            cmd += ["--min-depth", str(self.min_depth)]
        return cmd


def build_jobs(cfg: dict, refs: dict[str, str], out: Path) -> list[Job]:
    """Every run the configuration asks for, in a fixed order (the order of the tidy table)."""
    st = cfg["study"]
    nmax = max(st["budgets"])
    min_depth = st.get("min_depth")
    runs = out / "runs"
    jobs: list[Job] = []
    for scene in st["scenes"]:
        for crit in st["criteria"]:
            for s in range(1, int(st["seeds"]) + 1):
                jobs.append(Job(scene, crit, crit, s, nmax, refs[scene], runs / scene / f"{crit}-s{s}.h5", "study",
                                nmax, min_depth=min_depth))
        un = cfg.get("uniform", {})
        for d in un.get("depths", []):
            for s in range(1, int(un.get("seeds", 0)) + 1):
                jobs.append(Job(scene, f"uniform-d{d}", "uniform", s, nmax, refs[scene],
                                runs / scene / f"uniform-d{d}-s{s}.h5", "uniform", nmax * (1 + 0.3 * max(0, d - 5)),
                                grid_depth=d))
    of = cfg.get("open_floor", {})
    for crit in of.get("criteria", []):
        for s in range(1, int(of.get("seeds", 0)) + 1):
            n = int(of["photons"])
            jobs.append(Job("open-floor", crit, crit, s, n, "closed-form", runs / "open-floor" / f"{crit}-s{s}.h5",
                            "open", n * 0.3, min_depth=min_depth))
    for spec in peer_specs(cfg):
        scene, method = spec["scene"], spec.get("method", "")
        label = "peer-" + (method or "scene-default")
        for s in range(1, int(spec.get("seeds", 1)) + 1):
            n = int(spec["photons"])
            jobs.append(Job(scene, label, method, s, n, refs[scene], runs / scene / f"{label}-s{s}.h5", "peer",
                            n * (0.3 if scene == "open-floor" else 1)))
    return jobs


def peer_specs(cfg: dict) -> list[dict]:
    return cfg.get("peer", {}).get("run", [])


class Runner:
    """Runs jobs `jobs` at a time; a job whose file exists is reused unless `force`."""

    def __init__(self, hmcrad: str, scenes: Path, jobs: int, force: bool):
        self.hmcrad, self.scenes, self.jobs, self.force = hmcrad, scenes, jobs, force

    def run_all(self, jobs: list[Job]) -> None:
        todo = [j for j in jobs if self.force or not j.out.exists()]
        log(f"{len(jobs)} runs, {len(jobs) - len(todo)} cached, {len(todo)} to do on {self.jobs} cores")
        todo.sort(key=lambda j: -j.cost)
        t0, done = time.time(), 0
        with ThreadPoolExecutor(self.jobs) as pool:
            futures = {pool.submit(self._one, j): j for j in todo}
            for fut in as_completed(futures):
                fut.result()
                done += 1
                if done % 10 == 0 or done == len(todo):
                    log(f"  {done}/{len(todo)} runs, {time.time() - t0:.0f} s")

    def _one(self, j: Job) -> None:
        j.out.parent.mkdir(parents=True, exist_ok=True)
        cmd = j.command(self.hmcrad, self.scenes)
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr}")


def make_references(cfg: dict, hmcrad: str, scenes: Path, cache: Path) -> dict[str, str]:
    """The uniform-grid reference of every scene in [reference], made with mpirun unless cached."""
    refs = {}
    rc = cfg.get("reference", {})
    ranks = int(rc.get("ranks", 2))
    for scene, spec in rc.items():
        if not isinstance(spec, dict):
            continue
        path = Path(cache) / f"{scene}-d{spec['depth']}-n{spec['photons']}.h5"
        version = file_format_version(path)
        if path.exists() and version != FORMAT_VERSION:
            kept = path.with_suffix(f".v{version}.h5")
            log(f"{path} has format version {version}: kept as {kept}, making it again")
            path.rename(kept)
        if not path.exists():
            log(f"making reference {path} (mpirun -np {ranks})")
            env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                       OMPI_MCA_rmaps_base_oversubscribe="1")
            t0 = time.time()
            subprocess.run(["mpirun", "-np", str(ranks), hmcrad, "reference", str(scenes / f"{scene}.toml"),
                            "--depth", str(spec["depth"]), "--photons", str(spec["photons"]), "--cache", str(cache),
                            "-q"], check=True, env=env)
            log(f"  {path}: {time.time() - t0:.0f} s")
        refs[scene] = str(path)
    return refs
