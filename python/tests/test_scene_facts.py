"""The study's scene facts, derived from run files (/patches, /lights, /spheres): they must land where
scene1's landmarks are, move when the scene moves, and the closed form must agree with the program."""
import csv
import subprocess

import h5py
import numpy as np
import pytest

import hmcrad
from conftest import SOURCE_DIR, hmcrad_binary, run_scene
from hmcrad.study import analysis


def test_spheres_are_read_with_units(scene1_result):
    r = hmcrad.Result(scene1_result)
    assert r.spheres.name == ["glass"]
    assert r.spheres.centre.shape == (1, 3) and r.spheres.centre[0] == pytest.approx([3.4, 1.3, 3.2])
    assert r.spheres.radius == pytest.approx([0.6]) and r.spheres.ior == pytest.approx([1.5])
    assert r.units["spheres/centre"] == "m" and r.units["spheres/radius"] == "m" and r.units["spheres/ior"] == "1"


def test_scene1_landmarks_match_the_documented_places(scene1_result):
    """The caustic: the line from the light's centre (2.5, 3.99, 2.5) through the sphere's centre meets
    the floor at (3.8346, 0, 3.5383); the study used (3.84, 0, 3.54), rounded to 1 cm, so 0.01 m. The
    regions are exact: the light's 1 x 1 m footprint on the ceiling, the box's on the floor."""
    r = hmcrad.Result(scene1_result)
    (light, sphere, patch, point), = analysis.caustic_landmarks(r)
    assert r.patches.name[patch] == "floor"
    assert point == pytest.approx([3.84, 0.0, 3.54], abs=0.01)
    assert point == pytest.approx([2.5 + 0.9 * 3.99 / 2.69, 0.0, 2.5 + 0.7 * 3.99 / 2.69], abs=1e-9)
    regions = {name: (r.patches.name[p], np.minimum(lo, hi), np.maximum(lo, hi))
               for name, p, lo, hi in analysis.dark_regions(r)}
    name, lo, hi = regions["ceiling_above_light"]
    assert name == "ceiling" and lo == pytest.approx([2, 4, 2], abs=1e-9) and hi == pytest.approx([3, 4, 3], abs=1e-9)
    name, lo, hi = regions["floor_under_box"]
    assert name == "floor" and lo == pytest.approx([1, 0, 1], abs=1e-9) and hi == pytest.approx([2, 0, 2], abs=1e-9)


def test_moving_the_sphere_and_the_box_moves_their_regions(tmp_path):
    """scene1 with the sphere at z = 2.2 instead of 3.2 and the box moved to x 0.5..1.5, z 3..4: the caustic
    line now has direction (0.9, -2.69, -0.3) and meets the floor at z = 2.5 - 0.3 * 3.99 / 2.69, and the
    footprint follows the box. Constants that ignored the file would stay put and fail here."""
    text = (SOURCE_DIR / "config" / "scene1.toml").read_text()
    moved = text.replace("centre = [3.4, 1.3, 3.2]", "centre = [3.4, 1.3, 2.2]")
    moved = moved.replace("min = [1.0, 0.0, 1.0]", "min = [0.5, 0.0, 3.0]").replace("max = [2.0, 1.5, 2.0]", "max = [1.5, 1.5, 4.0]")
    assert "centre = [3.4, 1.3, 2.2]" in moved and "min = [0.5" in moved and "max = [1.5" in moved
    scene = tmp_path / "moved.toml"
    scene.write_text(moved)
    out = tmp_path / "moved.h5"
    subprocess.run([hmcrad_binary(), "run", str(scene), "--photons", "2000", "--out", str(out), "-q"], check=True)
    r = hmcrad.Result(out)
    (_, _, patch, point), = analysis.caustic_landmarks(r)
    assert r.patches.name[patch] == "floor"
    assert point == pytest.approx([2.5 + 0.9 * 3.99 / 2.69, 0.0, 2.5 - 0.3 * 3.99 / 2.69], abs=1e-9)
    _, p, lo, hi = dict((x[0], x) for x in analysis.dark_regions(r))["floor_under_box"]
    assert np.minimum(lo, hi) == pytest.approx([0.5, 0, 3], abs=1e-9) and np.maximum(lo, hi) == pytest.approx([1.5, 0, 4], abs=1e-9)


def test_a_file_without_spheres_is_refused_for_the_caustic(scene1_result, tmp_path):
    old = tmp_path / "before-spheres.h5"
    old.write_bytes(scene1_result.read_bytes())
    with h5py.File(old, "a") as f:
        del f["spheres"]
    r = hmcrad.Result(old)
    assert r.spheres is None
    with pytest.raises(hmcrad.FormatError, match=r"before-spheres\.h5: no /spheres group"):
        analysis.caustic_landmarks(r)


def test_closed_form_agrees_with_the_programs_point_reference(tmp_path):
    """open-floor has only direct light, so `hmcrad reference --points` (backward paths with next-event
    estimation, an unbiased estimate with a standard error per point) estimates exactly the closed form.
    Over 60 points z = (E_ref - E_closed) / se is standard normal: its mean lies within 4 / sqrt(60) = 0.52
    of 0 and its RMS within 4 sqrt(1 / 120) = 0.37 of 1 (4 sigma). The same check on a closed form 2% off
    must fail, so the test sees a bias that large (the points' relative standard errors are ~0.3%)."""
    r = hmcrad.Result(run_scene(tmp_path / "of.h5", "open-floor", "--photons", "1000"))
    floor = r.patches.index("floor")
    rng = np.random.default_rng(7)
    pts = r.patches.point(floor, rng.uniform(0, 1, 60), rng.uniform(0, 1, 60))
    (tmp_path / "p.csv").write_text("x,y,z\n" + "".join(f"{x!r},{y!r},{z!r}\n" for x, y, z in pts))
    subprocess.run([hmcrad_binary(), "reference", str(SOURCE_DIR / "config" / "open-floor.toml"), "--points",
                    str(tmp_path / "p.csv"), "--paths", "4096", "--out", str(tmp_path / "t.csv")], check=True,
                   capture_output=True)
    with open(tmp_path / "t.csv") as fh:
        rows = list(csv.DictReader(fh))
    ref = np.array([[float(row[f"E_{c}"]) for c in "rgb"] for row in rows])
    se = np.array([[float(row[f"E_se_{c}"]) for c in "rgb"] for row in rows])
    exact = analysis.direct_irradiance(r, floor, pts)

    def consistent(closed):
        z = ((ref - closed) / se)[:, 0]  # the channels share their paths: one is the independent sample
        return abs(z.mean()) < 4 / np.sqrt(len(z)) and abs(np.sqrt(np.mean(z ** 2)) - 1) < 4 * np.sqrt(1 / (2 * len(z)))

    assert consistent(exact)
    assert not consistent(exact * 1.02)
    # and the open-floor children the stability analysis compares are those irradiances
    fn = analysis.open_floor_children_fn(r)
    kids = fn(floor, 0, 0, 0)
    centre = analysis.direct_irradiance(r, floor, r.patches.point(floor, [0.25], [0.25]))[0]
    assert kids[0] == pytest.approx(centre, rel=0.05)
