"""hmcrad.Result against files the program writes: the facts it reads must agree with the scene and
with each other, so that a wrong order, frame or unit in the writer or the reader fails here."""
import datetime
import subprocess

import h5py
import numpy as np
import pytest

import hmcrad
from conftest import hmcrad_binary, run_scene


def test_patches_are_the_scene_surfaces_in_order(scene1_result):
    r = hmcrad.Result(scene1_result)
    P = r.patches
    assert P.name[:2] == ["floor", "ceiling"]
    assert "occluder.top" in P.name and "occluder.bottom" not in P.name  # the box's omitted face
    assert P.area[P.index("floor")] == pytest.approx(25.0)
    assert P.area[P.index("occluder.top")] == pytest.approx(1.0)
    assert P.reflectance[P.index("ceiling")] == pytest.approx([0.8, 0.7, 0.2])
    # the front of every room surface faces the room's centre, of the occluder's faces away from the box
    room, box = np.array([2.5, 2.0, 2.5]), np.array([1.5, 0.75, 1.5])
    for i, name in enumerate(P.name):
        mid = P.point(i, 0.5, 0.5)
        towards = box - mid if name.startswith("occluder") else room - mid
        assert (np.dot(P.normal()[i], towards) > 0) != name.startswith("occluder"), name
    assert r.units["patches/area"] == "m^2" and r.units["leaves/irradiance"] == "W/m^2"


def leaf_areas(lv):
    c = lv.corners
    second = np.nan_to_num(np.linalg.norm(np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 0]), axis=1))  # 0 for triangles
    return 0.5 * (np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1) + second)


@pytest.mark.parametrize("which", ["scene1_result", "triangles_result"])
def test_leaves_tile_each_patch_and_the_mesh_covers_them(which, request):
    r = hmcrad.Result(request.getfixturevalue(which))
    lv = r.leaves
    per_patch = np.bincount(lv.patch, weights=leaf_areas(lv), minlength=len(r.patches))
    assert per_patch == pytest.approx(r.patches.area, rel=1e-9)
    m = r.leaf_mesh()
    assert len(m.triangles) == 2 * len(lv) - lv.is_triangle.sum()
    v = m.vertices[m.triangles]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert 0.5 * np.linalg.norm(n, axis=1).sum() == pytest.approx(r.patches.area.sum())
    assert (np.einsum("ij,ij->i", n, r.patches.normal()[m.patch]) > 0).all()  # counter-clockwise from the front
    pick = np.arange(0, len(lv), max(1, len(lv) // 50))
    assert (r.probe(lv.centre[pick]).leaf == pick).all()


def test_triangle_patches_are_marked(triangles_result):
    r = hmcrad.Result(triangles_result)
    tri = r.patches.kind == hmcrad.result.TRIANGLE
    assert tri.any()
    assert r.patches.area[tri] == pytest.approx(0.5 * np.linalg.norm(np.cross(r.patches.edge_u[tri], r.patches.edge_v[tri]), axis=1))
    assert r.leaves.is_triangle[np.isin(r.leaves.patch, np.flatnonzero(tri))].all()


def test_leaf_corners_are_the_patch_frame(scene1_result):
    r = hmcrad.Result(scene1_result)
    lv = r.leaves
    c = lv.corners
    # corners are the patch frame at the leaf's (s, t) bounds
    i = int(np.argmax(lv.depth))
    p = lv.patch[i]
    s0, t0, s1, t1 = lv.bounds[i]
    assert c[i, 2] == pytest.approx(r.patches.point(p, s1, t1))
    assert c[i, 0] == pytest.approx(r.patches.point(p, s0, t0))


def test_probe_finds_the_leaf_a_point_lies_in(scene1_result):
    r = hmcrad.Result(scene1_result)
    lv = r.leaves
    pick = np.arange(0, len(lv), max(1, len(lv) // 50))
    pr = r.probe(lv.centre[pick])
    assert (pr.leaf == pick).all()
    assert pr.irradiance == pytest.approx(lv.irradiance[pick])
    off = r.probe([[2.5, 2.0, 2.5]])  # the room's centre: on no surface
    assert off.patch[0] == -1 and np.isnan(off.irradiance).all()


def test_leaf_mesh_covers_the_surfaces_with_leaf_values(scene1_result):
    r = hmcrad.Result(scene1_result)
    m = r.leaf_mesh()
    assert len(m.triangles) == 2 * len(r.leaves)
    v = m.vertices[m.triangles]
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    assert area.sum() == pytest.approx(r.patches.area.sum())
    assert m.radiosity[m.triangles[:, 0]] == pytest.approx(r.leaves.radiosity[m.leaf])
    # counter-clockwise seen from the front: the triangle normal is the patch's
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert (np.einsum("ij,ij->i", n, r.patches.normal()[m.patch]) > 0).all()


def test_provenance_and_history(scene1_result):
    r = hmcrad.Result(scene1_result)
    pv = r.provenance
    assert "run" in pv["command_line"] and str(scene1_result) in pv["command_line"]
    datetime.datetime.strptime(pv["time_utc"], "%Y-%m-%dT%H:%M:%SZ")
    assert len(pv["hosts"]) == pv["ranks"] == 1 and pv["hosts"][0]
    assert pv["source_revision"]
    assert r.history["photons"][-1] == r.photons == 20000
    assert len(r.history["seconds"]) == len(r.history["photons"])
    with h5py.File(scene1_result) as f:  # variable-length UTF-8: h5py gives str, not bytes
        assert isinstance(f.attrs["filetype"], str) and isinstance(f["run"].attrs["method"], str)


def test_standard_error_matches_the_spread_between_seeds(tmp_path):
    """Two independent runs on a fixed grid: (E1 - E2) / sqrt(se1^2 + se2^2) over leaves is standard
    normal if the standard errors are right. Over n leaves the sample std of n standard normals has a
    std of about 1 / sqrt(2 n) (0.03 for the ~500 leaves used): [0.85, 1.15] is a 5-sigma band, while
    errors off by sqrt(2) (a missing or doubled variance term) land at 0.71 or 1.41."""
    a, b = (hmcrad.Result(run_scene(tmp_path / f"s{s}.h5", "scene1", "--method", "uniform", "--grid-depth", "3",
                                    "--photons", "100000", "--seed", str(s))) for s in (1, 2))
    assert (a.leaves.node == b.leaves.node).all()
    ok = (a.leaves.hits > 100) & (b.leaves.hits > 100)
    assert ok.sum() > 300
    z = (a.leaves.irradiance - b.leaves.irradiance)[ok] / np.hypot(a.leaves.irradiance_stderr, b.leaves.irradiance_stderr)[ok]
    assert 0.85 < z.std() < 1.15
    assert a.leaves.radiosity_stderr == pytest.approx(a.leaves.irradiance_stderr * a.patches.reflectance[a.leaves.patch])


def test_other_versions_are_refused_clearly(tmp_path):
    old = tmp_path / "old.h5"
    with h5py.File(old, "w") as f:
        f.attrs["filetype"] = np.bytes_("hmcrad-result")
        f.attrs["format_version"] = np.int64(1)
    with pytest.raises(hmcrad.FormatError, match=r"old\.h5: format version 1; this package reads version 2"):
        hmcrad.Result(old)
    other = tmp_path / "other.h5"
    h5py.File(other, "w").close()
    with pytest.raises(hmcrad.FormatError, match="not an hmcrad result"):
        hmcrad.Result(other)
    # and the program refuses it too, with exit code 2 and the file's name
    p = subprocess.run([hmcrad_binary(), "render", str(old), "-o", str(tmp_path / "x.exr")], capture_output=True,
                       text=True)
    assert p.returncode == 2 and "old.h5" in p.stderr and "version 1" in p.stderr


def _doc_rows():
    """(first cell, whole row) of every table row in docs/results-format.md."""
    from conftest import SOURCE_DIR
    rows = []
    for line in (SOURCE_DIR / "docs" / "results-format.md").read_text().splitlines():
        if line.startswith("| `"):
            rows.append((line.split(" | ")[0], line))
    return rows


def _documented(rows, group, name, kind):
    """Whether docs/results-format.md names `name` (kind "group", "dataset" or "attribute") in `group`:
    a group by any row of its members; a dataset by its own row (`/group/name`) or the row of the
    group's members (`/group/*`); a group's attribute in a row for the group (`/group` attrs, or its
    members' row)."""
    g = group.rstrip("/")
    for first, row in rows:
        if kind == "group" and (f"`{g}/{name}/" in first or f"`{g}/{name}`" in first):
            return True
        if kind == "dataset" and (f"`{g}/{name}`" in first or (f"`{g}/*`" in first and f"`{name}`" in row)):
            return True
        if kind == "attribute" and (f"`{group}` attr" in first or f"`{g}/*`" in first) and f"`{name}`" in row:
            return True
    return False


@pytest.mark.parametrize("scene", ["scene1", "scene1-mesh"])
def test_docs_name_every_group_dataset_and_attribute(scene, tmp_path):
    """Every name a result holds (a mesh scene adds /scene/mesh_files) is in docs/results-format.md,
    and every units attribute is one of the units it lists. The check is shown to fail on a name the
    docs do not have."""
    path = run_scene(tmp_path / f"{scene}.h5", scene, "--photons", "5000")
    rows = _doc_rows()
    missing, units = [], set()
    with h5py.File(path) as f:
        def visit(obj):
            group = obj.name if isinstance(obj, h5py.Group) else obj.parent.name
            for a in obj.attrs:
                if a == "units":
                    units.add(obj.attrs[a])
                elif isinstance(obj, h5py.Group) and not _documented(rows, group, a, "attribute"):
                    missing.append(f"{obj.name} attr {a}")
                elif isinstance(obj, h5py.Dataset) and f"`{a}`" not in "".join(r for _, r in rows):
                    missing.append(f"{obj.name} attr {a}")
            kind = "group" if isinstance(obj, h5py.Group) else "dataset"
            if obj.name != "/" and not _documented(rows, obj.parent.name, obj.name.rsplit("/", 1)[1], kind):
                missing.append(obj.name)
        visit(f)
        f.visititems(lambda _, obj: visit(obj))
    assert not missing, f"not in docs/results-format.md: {missing}"
    assert units <= {"m", "m^2", "W", "W/m^2", "s", "1"}, units
    assert not _documented(rows, "/leaves", "no_such_dataset", "dataset")
    assert not _documented(rows, "/run", "no_such_attribute", "attribute")
    assert not _documented(rows, "/", "no_such_group", "group")


@pytest.mark.parametrize("which", ["scene1_result", "triangles_result"])
def test_probe_agrees_with_the_program(which, request, tmp_path):
    """Result.probe against `hmcrad probe` on the same points, 2000 random points on the patches plus
    every leaf corner (points on edges between leaves, where the descent's tie rule decides): the same
    patch, and the irradiance equal to 1e-12 relative (the program prints 17 digits; /leaves holds the
    same doubles it evaluates, so only a wrong leaf can differ, by far more)."""
    path = request.getfixturevalue(which)
    r = hmcrad.Result(path)
    rng = np.random.default_rng(3)
    p = rng.integers(0, len(r.patches), 2000)
    s, t = rng.uniform(0, 1, 2000), rng.uniform(0, 1, 2000)
    tri = r.patches.kind[p] == hmcrad.result.TRIANGLE
    s, t = np.where(tri & (s + t > 1), 1 - s, s), np.where(tri & (s + t > 1), 1 - t, t)
    corners = r.leaves.corners.reshape(-1, 3)
    pts = np.concatenate([r.patches.point(p, s, t), corners[~np.isnan(corners[:, 0])]])
    (tmp_path / "p.csv").write_text("x,y,z\n" + "".join(f"{x!r},{y!r},{z!r}\n" for x, y, z in pts))
    # /leaves holds each leaf's own value; where the program offers other estimators, ask for that one
    leaves_only = ["--estimator", "leaves"] if "--estimator" in subprocess.run(
        [hmcrad_binary(), "probe", "--help"], capture_output=True, text=True).stdout else []
    out = subprocess.run([hmcrad_binary(), "probe", str(path), "--points", str(tmp_path / "p.csv"), *leaves_only],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    rows = [line.split(",") for line in out[1:]]
    assert len(rows) == len(pts)
    names = np.array([row[3] for row in rows])
    prog = np.array([[float(x) for x in row[4:7]] for row in rows])
    pr = r.probe(pts)
    assert (np.array(r.patches.name)[pr.patch] == names).all()
    assert pr.irradiance == pytest.approx(prog, rel=1e-12, abs=1e-300)
    # and the check can fail: taking, for each leaf corner, the leaf it is a corner of (another rule a
    # reader might use) disagrees with the program on many of them
    valid = ~np.isnan(corners[:, 0])
    owner = np.repeat(np.arange(len(r.leaves)), 4)[valid]
    assert (r.leaves.irradiance[owner] != prog[len(p):]).any(axis=1).sum() > len(owner) // 10


def _ply_ascii(path):
    """(positions (V, 3), radiosity (V, 3), faces (T, 3)) of the ASCII PLY `hmcrad export --ascii` writes."""
    lines = path.read_text().splitlines()
    end = lines.index("end_header")
    nv = int(next(x for x in lines if x.startswith("element vertex")).split()[2])
    v = np.array([[float(x) for x in line.split()[:6]] for line in lines[end + 1:end + 1 + nv]])
    faces = np.array([[int(x) for x in line.split()[1:4]] for line in lines[end + 1 + nv:] if line.strip()])
    return v[:, :3], v[:, 3:6], faces


def _edge_use(r, tri, p):
    """A patch's edges (sorted vertex pairs), how many of `tri` use each, and whether each lies inside the
    patch (its midpoint off the patch's boundary)."""
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    m = r.mesh()
    _, st = r.locate(m.vertices[uniq].mean(axis=1), patches=[p])
    s, t = st[:, 0], st[:, 1]
    boundary = np.isclose(s, 0) | np.isclose(t, 0)
    boundary |= np.isclose(s + t, 1) if r.patches.kind[p] == hmcrad.result.TRIANGLE else np.isclose(s, 1) | np.isclose(t, 1)
    return uniq, count, ~boundary


@pytest.mark.parametrize("which", ["scene1_result", "triangles_result"])
def test_mesh_is_the_programs_watertight_triangulation(which, request, tmp_path):
    """Result.mesh() is the T-vertex-free triangulation on shared vertices: on every (flat) patch each
    interior edge belongs to exactly two triangles and each boundary edge to one; no two vertices of a
    patch coincide; the triangles tile the patch, counter-clockwise from its front; and it is what
    `hmcrad export --interpolate` writes (the PLY keeps float32: 1e-6). Dropping one triangle must show
    up as a crack, so the edge check can fail."""
    path = request.getfixturevalue(which)
    r = hmcrad.Result(path)
    m = r.mesh()
    P = r.patches
    for p in range(len(P)):
        tri = m.triangles[m.patch == p]
        used = np.unique(tri)
        assert len(np.unique(np.round(m.vertices[used], 9), axis=0)) == len(used), P.name[p]  # shared, not repeated
        _, count, inner = _edge_use(r, tri, p)
        assert (count[inner] == 2).all() and (count[~inner] == 1).all(), P.name[p]
    floor = m.triangles[m.patch == 0]
    _, count, inner = _edge_use(r, floor[1:], 0)
    assert (count[inner] == 1).any()
    v = m.vertices[m.triangles]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert np.bincount(m.patch, 0.5 * np.linalg.norm(n, axis=1), len(P)) == pytest.approx(P.area, rel=1e-9)
    assert (np.einsum("ij,ij->i", n, P.normal()[m.patch]) > 0).all()
    assert (r.leaves.patch[m.leaf] == m.patch).all()
    vertex_patch = np.zeros(len(m.vertices), int)
    vertex_patch[m.triangles.ravel()] = np.repeat(m.patch, 3)
    assert m.radiosity == pytest.approx(m.irradiance * P.reflectance[vertex_patch], rel=1e-12)
    ply = tmp_path / "m.ply"
    subprocess.run([hmcrad_binary(), "export", str(path), "--interpolate", "--ascii", "-q", "-o", str(ply)], check=True)
    pos, rad, faces = _ply_ascii(ply)
    assert (faces == m.triangles).all()
    assert pos == pytest.approx(m.vertices, rel=1e-6, abs=1e-6)
    assert rad == pytest.approx(m.radiosity, rel=1e-6, abs=1e-6 * m.radiosity.max())


def test_a_file_without_mesh_says_so(scene1_result, tmp_path):
    """Checkpoints carry no /mesh (they are for resuming): mesh() names the file and the way out, and
    leaf_mesh() still works. (A copy edited with h5py stands in for a checkpoint: this reader does not
    check the checksum block.)"""
    ck = tmp_path / "s.ck.h5"
    ck.write_bytes(scene1_result.read_bytes())
    with h5py.File(ck, "a") as f:
        del f["mesh"]
        f.attrs["filetype"] = "hmcrad-checkpoint"
    r = hmcrad.Result(ck)
    assert len(r.leaf_mesh().triangles) == 2 * len(r.leaves)
    with pytest.raises(hmcrad.FormatError, match=r"s\.ck\.h5: no /mesh group \(a checkpoint\).*leaf_mesh\(\)"):
        r.mesh()
