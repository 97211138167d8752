"""The study's pure pieces: job building, noise correction, interpolation and summaries."""
import math
from pathlib import Path

import pytest

from hmcrad.study.analysis import corrected, interp_loglog, photons_at_error, summarise
from hmcrad.study.jobs import build_jobs

CFG = {
    "study": {"scenes": ["scene1"], "criteria": ["count", "variance"], "seeds": 2, "budgets": [1000, 5000],
              "min_depth": 0},
    "uniform": {"depths": [3], "seeds": 1},
    "open_floor": {"criteria": ["count"], "seeds": 1, "photons": 2000},
    "peer": {"run": [{"scene": "scene1", "method": "", "photons": 7000, "seeds": 1, "times": [1.0], "targets": [0.1]}]},
}


def test_build_jobs_covers_every_cell_once():
    jobs = build_jobs(CFG, {"scene1": "ref.h5"}, Path("out"))
    kinds = [j.kind for j in jobs]
    assert kinds.count("study") == 4 and kinds.count("uniform") == 1
    assert kinds.count("open") == 1 and kinds.count("peer") == 1
    assert len({j.out for j in jobs}) == len(jobs)  # no two jobs write the same file
    study = [j for j in jobs if j.kind == "study"]
    assert all(j.photons == 5000 and j.min_depth == 0 for j in study)
    peer = next(j for j in jobs if j.kind == "peer")
    assert peer.label == "peer-scene-default" and peer.method == "" and peer.min_depth is None


def test_job_command_passes_the_settings_it_holds():
    j = next(j for j in build_jobs(CFG, {"scene1": "ref.h5"}, Path("out")) if j.kind == "uniform")
    cmd = j.command("hmcrad", Path("config"))
    assert cmd[:3] == ["hmcrad", "run", str(Path("config") / "scene1.toml")]
    assert cmd[cmd.index("--grid-depth") + 1] == "3" and "--min-depth" not in cmd
    peer = next(j for j in build_jobs(CFG, {"scene1": "ref.h5"}, Path("out")) if j.kind == "peer")
    assert "--method" not in peer.command("hmcrad", Path("config"))  # the scene file's own method


def test_corrected_removes_noise_in_quadrature():
    assert corrected(0.5, 0.3) == pytest.approx(0.4)
    assert corrected(0.1, 0.2) == 0.0  # noise larger than the error: clamped, not imaginary
    assert corrected(-1.0, 0.1) == -1.0  # "not measured" stays so


def test_loglog_interpolation_is_exact_on_power_laws():
    xs = [1e4, 1e5, 1e6]
    ys = [x ** -0.5 for x in xs]
    assert interp_loglog(xs, ys, 3e5) == pytest.approx(3e5 ** -0.5)
    assert math.isnan(interp_loglog(xs, ys, 1e7))  # no extrapolation
    assert photons_at_error(xs, ys, 2e-3) == pytest.approx(2.5e5)


def test_summarise_means_and_sample_std_per_cell():
    rows = [dict(scene="s", criterion="c", photons=10, seconds=1.0 * k, leaves=k, error_constant=0.1 * k,
                 error_interpolated=0.2, error_constant_corrected=0.1, error_interpolated_corrected=0.1)
            for k in (1, 2, 3)]
    rows.append(dict(rows[0], photons=11))  # not a budget: left out
    (d,) = summarise(rows, {10})
    assert d["runs"] == 3 and d["leaves_mean"] == pytest.approx(2.0)
    assert d["error_constant_std"] == pytest.approx(0.1)  # sample std (ddof 1) of 0.1, 0.2, 0.3
