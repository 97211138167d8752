"""The study's analyses of run files: tidy history rows, summaries over seeds, the forest analyses behind
"Stability where methods fail", reference discretisation and the peer table."""
import math

import h5py
import numpy as np

from ..result import TRIANGLE, FormatError, Result

# Every scene fact below (where a caustic falls, which surface a box shades, Lambert's closed form) is
# derived from a run file's /patches, /lights and /spheres, so a moved sphere or box moves its region.
BOX_FACES = ("bottom", "top", "x-", "x+", "z-", "z+")  # the BOX.FACE patch names (docs/results-format.md)


def light_centres(result):
    """(N, 3) the centre of each light: a parallelogram's middle, a triangle's centroid."""
    L = result.lights
    w = np.where(L.kind == TRIANGLE, 1.0 / 3.0, 0.5)[:, None]
    return L.origin + w * (L.edge_u + L.edge_v)


def light_corners(result, i):
    """(k, 3) light i's corners in its own winding (4, or 3 for a triangle)."""
    L = result.lights
    o, u, v = L.origin[i], L.edge_u[i], L.edge_v[i]
    return np.array([o, o + u, o + v] if L.kind[i] == TRIANGLE else [o, o + u, o + u + v, o + v])


def caustic_landmarks(result):
    """Where each glass sphere focuses each light: [(light, sphere, patch, world point)]. A ball lens
    focuses a source on the line from the source through its centre, so the landmark is the first
    surface that line meets beyond the sphere (on scene1, the floor around (3.84, 0, 3.54))."""
    if result.spheres is None:
        raise FormatError(f"{result.path}: no /spheres group (written before it was added); run the scene again "
                          "with this hmcrad (scripts/study --force remakes cached runs) to locate its caustic")
    out = []
    for li, c in enumerate(light_centres(result)):
        for si, centre in enumerate(result.spheres.centre):
            patch, _, dist = result.cast(centre, centre - c)
            if patch[0] >= 0:
                d = (centre - c) * dist[0]
                out.append((li, si, int(patch[0]), centre + d))
    return out


def _region(result, patch, st):
    """A patch's (s, t) bounding box of points `st` (k, 2), clipped to the patch, as world corners."""
    lo, hi = np.clip(st.min(axis=0), 0, 1), np.clip(st.max(axis=0), 0, 1)
    return result.patches.point(patch, *lo), result.patches.point(patch, *hi)


def shade_behind_light(result, i=0):
    """The region light i shades on the surface behind it (its back faces it; scene1's ceiling just
    above the light): (patch, lo, hi), the light's corners cast along its back normal."""
    L = result.lights
    back = -np.cross(L.edge_u[i], L.edge_v[i])
    patch, st, _ = result.cast(light_corners(result, i), back)
    if (patch < 0).any() or (patch != patch[0]).any():
        return None
    return (int(patch[0]), *_region(result, int(patch[0]), st))


def box_footprints(result):
    """Each box's footprint on the surface it stands on: [(box, patch, lo, hi)]. A box is the patches
    named BOX.FACE; "down" is the back of its top face (or the front of its bottom); the surface is the
    first other patch below its centre, and the footprint the box's corners projected onto it."""
    P = result.patches
    boxes = {}
    for i, name in enumerate(P.name):
        box, _, face = name.rpartition(".")
        if box and face in BOX_FACES:
            boxes.setdefault(box, {})[face] = i
    nrm = P.normal()
    out = []
    for box, faces in boxes.items():
        if "top" not in faces and "bottom" not in faces:
            continue
        down = -nrm[faces["top"]] if "top" in faces else nrm[faces["bottom"]]
        idx = list(faces.values())
        corners = np.concatenate([[P.origin[i], P.point(i, 1, 0), P.point(i, 1, 1), P.point(i, 0, 1)] for i in idx])
        patch, _, _ = result.cast(corners.mean(axis=0), down, exclude=idx)
        if patch[0] < 0:
            continue
        p = int(patch[0])
        st = result._patch_coordinates(corners)[:, p, :2]
        out.append((box, p, *_region(result, p, st)))
    return out


def dark_regions(result):
    """The study's dark regions, [(name, patch, lo, hi)], lo and hi world corners on the patch: the
    surface behind the first light (scene1's ceiling above the light, which shades it) and the footprint
    of the first box (scene1's sealed floor under the box)."""
    out = []
    behind = shade_behind_light(result) if len(result.lights) else None
    if behind is not None:
        out.append(("ceiling_above_light", *behind))
    feet = box_footprints(result)
    if feet:
        out.append(("floor_under_box", *feet[0][1:]))
    return out


def direct_irradiance(result, patch, points):
    """Lambert's closed form of the irradiance (N, 3), W/m^2, straight from every light of the file at
    points (N, 3) on `patch` (facing its normal), without occlusion: the formula of hmcrad's own
    closed form (`--reference closed-form`, src/evaluate.cpp), the exact answer on open-floor. For a
    polygon light, F = |sum_i angle_i n . unit(r_i x r_i+1)| / 2 pi; a point behind a light gets none."""
    pts = np.atleast_2d(np.asarray(points, float))
    n = result.patches.normal()[patch]
    L = result.lights
    e = np.zeros((len(pts), 3))
    for i in range(len(L)):
        v = light_corners(result, i)
        f = np.zeros(len(pts))
        for k in range(len(v)):
            a = v[k] - pts
            b = v[(k + 1) % len(v)] - pts
            a /= np.linalg.norm(a, axis=1)[:, None]
            b /= np.linalg.norm(b, axis=1)[:, None]
            c = np.cross(a, b)
            ln = np.linalg.norm(c, axis=1)
            ang = np.arctan2(ln, np.sum(a * b, axis=1))
            f += np.where(ln > 0, ang * (c @ n) / np.where(ln > 0, ln, 1), 0)
        f = np.abs(f) / (2 * math.pi)
        front = (pts - L.origin[i]) @ np.cross(L.edge_u[i], L.edge_v[i]) > 0
        e += np.where(front, f, 0)[:, None] * (L.power[i] / L.area[i])[None]
    return e


def reference_noise(path):
    if path == "closed-form":
        return 0.0
    with h5py.File(path, "r") as f:
        return float(f["run"].attrs["reference_noise"])


def corrected(e, n):
    return math.sqrt(max(0.0, e * e - n * n)) if e >= 0 else -1.0


def history_rows(path, scene, criterion, seed, noise):
    with h5py.File(path, "r") as f:
        h = f["history"]
        ph, ec, ei = h["photons"][()], h["error"][()], h["error_interpolated"][()]
        lv, nd = h["leaves"][()], h["nodes"][()]
        secs = f["provenance/epoch_seconds"][()]
    rows = []
    for i in range(len(ph)):
        if ec[i] < 0:
            continue
        rows.append(dict(scene=scene, criterion=criterion, seed=seed, photons=int(ph[i]), seconds=float(secs[i]),
                         leaves=int(lv[i]), nodes=int(nd[i]), error_constant=float(ec[i]),
                         error_interpolated=float(ei[i]), error_constant_corrected=corrected(float(ec[i]), noise),
                         error_interpolated_corrected=corrected(float(ei[i]), noise), reference_noise=noise))
    return rows


def summarise(rows, budgets):
    cells = {}
    for r in rows:
        if r["photons"] in budgets:
            cells.setdefault((r["scene"], r["criterion"], r["photons"]), []).append(r)
    out = []
    for (scene, crit, ph), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2])):
        d = dict(scene=scene, criterion=crit, photons=ph, runs=len(rs))
        for c in ["seconds", "leaves", "error_constant", "error_interpolated", "error_constant_corrected",
                  "error_interpolated_corrected"]:
            v = np.array([r[c] for r in rs], float)
            d[c + "_mean"] = float(v.mean())
            d[c + "_std"] = float(v.std(ddof=1)) if len(v) > 1 else 0.0
            d[c + "_var"] = float(v.var(ddof=1)) if len(v) > 1 else 0.0
        out.append(d)
    return out


def cell(summary, scene, crit, ph):
    for d in summary:
        if d["scene"] == scene and d["criterion"] == crit and d["photons"] == ph:
            return d
    return None


class Forest:
    """A run file's forest and leaves for the stability analyses; scene facts (patch names and frames)
    come from the file's /patches through hmcrad.Result."""

    def __init__(self, path):
        self.result = Result(path)
        self.names = self.result.patches.name
        with h5py.File(path, "r") as f:
            g = f["forest"]
            for k in ["parent", "first_child", "patch", "depth", "role", "ix", "iy", "start_photon", "hits"]:
                setattr(self, k, g[k][()].astype(np.int64))
            self.weight = g["weight"][()]
            lv = f["leaves"]
            self.leaf_patch, self.leaf_depth = lv["patch"][()], lv["depth"][()]
            self.leaf_bounds, self.leaf_hits = lv["bounds"][()], lv["hits"][()].astype(np.int64)
            self.photons = int(f["run"].attrs["photons_done"])
        self.index = {(int(p), int(d), int(x), int(y)): i for i, (p, d, x, y, r) in
                      enumerate(zip(self.patch, self.depth, self.ix, self.iy, self.role)) if r != 2}

    def resolved_at(self, patch, s, t, depth):
        """Photon count at which the current leaf containing (s, t) first reached `depth` (None: never).
        A depth-d node becomes current when its parent splits; its own previews are created then, so
        their start_photon is that moment."""
        m = 1 << depth
        i = self.index.get((patch, depth, min(int(s * m), m - 1), min(int(t * m), m - 1)))
        if i is None:
            return None
        if depth == 0:
            return 0
        c = self.first_child[i]
        if c < 0:  # at the depth limit: no previews; its parent's split time is its siblings' children's
            return None
        return int(self.start_photon[c])

    def region_leaves(self, patch, lo, hi):
        """Leaves of `patch` lying inside the world box [lo, hi] (on the patch's plane)."""
        _, st = self.result.locate([lo, hi], patches=[patch])
        (s0, t0), (s1, t1) = np.minimum(st[0], st[1]), np.maximum(st[0], st[1])
        b = self.leaf_bounds
        eps = 1e-9  # leaves lying inside the region
        sel = (self.leaf_patch == patch) & (b[:, 0] >= s0 - eps) & (b[:, 2] <= s1 + eps) & (b[:, 1] >= t0 - eps) & (b[:, 3] <= t1 + eps)
        return sel


def reference_levels(ref_path):
    """Per patch, the reference's radiosity block means at every depth 0..D (uniform grid D): arrays
    (2^d, 2^d, 3) indexed [ix, iy]."""
    with h5py.File(ref_path, "r") as f:
        lv = f["leaves"]
        patch, depth, bounds, rad = lv["patch"][()], lv["depth"][()], lv["bounds"][()], lv["radiosity"][()]
    D = int(depth.max())
    m = 1 << D
    levels = {}
    for p in np.unique(patch):
        sel = patch == p
        grid = np.zeros((m, m, 3))
        ix = np.rint(bounds[sel, 0] * m).astype(int)
        iy = np.rint(bounds[sel, 1] * m).astype(int)
        grid[ix, iy] = rad[sel]
        lev = {D: grid}
        for d in range(D - 1, -1, -1):
            g = lev[d + 1]
            lev[d] = 0.25 * (g[0::2, 0::2] + g[1::2, 0::2] + g[0::2, 1::2] + g[1::2, 1::2])
        levels[int(p)] = lev
    return levels, D


def useless_splits(forest, true_children, max_parent_depth, tol=0.03):
    """Splits (interior nodes) whose four children's true radiosity differs from their mean by less than
    `tol` in every channel: refinement that buys nothing at the criteria's thresholds (6%..33%)."""
    interior = np.where((forest.role == 0) & (forest.depth <= max_parent_depth))[0]
    useless = total = 0
    for i in interior:
        vals = true_children(int(forest.patch[i]), int(forest.depth[i]), int(forest.ix[i]), int(forest.iy[i]))
        if vals is None:
            continue
        mean = vals.mean(axis=0)
        ok = mean > 1e-12 * max(1e-300, mean.max())
        if not ok.any():
            continue
        dev = np.max(np.abs(vals[:, ok] / mean[ok] - 1))
        total += 1
        useless += dev < tol
    return useless, total


def ref_children_fn(levels, D):
    def fn(p, d, ix, iy):
        if d + 1 > D - 2 or p not in levels:  # children must cover >= 4 x 4 reference cells
            return None
        g = levels[p][d + 1]
        return np.array([g[2 * ix + (c & 1), 2 * iy + (c >> 1)] for c in range(4)])
    return fn


def open_floor_children_fn(result, n=8):
    """True children values on open-floor's floor: the closed form's irradiance (direct_irradiance), from
    the floor's frame and the lights read from the run file."""
    floor = result.patches.index("floor")
    u = (np.arange(n) + 0.5) / n

    def fn(p, d, ix, iy):
        vals = []
        h = 1.0 / (1 << (d + 1))
        for c in range(4):
            s0 = (2 * ix + (c & 1)) * h
            t0 = (2 * iy + (c >> 1)) * h
            S, T = np.meshgrid(s0 + u * h, t0 + u * h)
            pts = result.patches.point(floor, S.ravel(), T.ravel())
            vals.append(direct_irradiance(result, floor, pts).mean(axis=0))
        return np.array(vals)
    return fn


def interp_loglog(xs, ys, x):
    xs, ys = np.log(np.asarray(xs, float)), np.log(np.asarray(ys, float))
    o = np.argsort(xs)
    xs, ys = xs[o], ys[o]
    if x <= 0 or math.log(x) < xs[0] or math.log(x) > xs[-1]:
        return float("nan")
    return float(math.exp(np.interp(math.log(x), xs, ys)))


def photons_at_error(photons, errors, e):
    """Photons at which a (decreasing) mean-error curve reaches e, by log-log interpolation."""
    lp, le = np.log(np.asarray(photons, float)), np.log(np.asarray(errors, float))
    for k in range(len(lp) - 1):
        a, b = le[k], le[k + 1]
        if (a - math.log(e)) * (b - math.log(e)) <= 0 and a != b:
            w = (math.log(e) - a) / (b - a)
            return float(math.exp(lp[k] + w * (lp[k + 1] - lp[k])))
    return float("nan")


def reference_discretisation(scene, path, levels, D, noise_D):
    """Relative RMS difference between the reference's block means at depth d and d+1 (nested L2 projections
    of the same photons, so ||B - P_d B||^2 = ||B - P_{d+1} B||^2 + diff^2), corrected for the noise part
    n_{d+1}^2 - n_d^2 with n_d = n_D 2^(d - D) (white noise per cell)."""
    areas = Result(path).patches.area
    total = areas.sum()
    ref_mean = sum(areas[p] * levels[p][0][0, 0] for p in levels) / total  # (3,)
    rows = []
    for d in range(max(0, D - 4), D):
        sq = np.zeros(3)
        for p, lev in levels.items():
            fine = lev[d + 1]
            coarse = np.repeat(np.repeat(lev[d], 2, axis=0), 2, axis=1)
            sq += areas[p] * ((fine - coarse) ** 2).mean(axis=(0, 1))
        diff = math.sqrt(sq.sum() / 3 / total) / (ref_mean.sum() / 3)
        n1, n0 = noise_D * 2.0 ** (d + 1 - D), noise_D * 2.0 ** (d - D)
        rows.append(dict(scene=scene, depth=d, next_depth=d + 1, difference=diff, noise_part=math.sqrt(n1 ** 2 - n0 ** 2),
                         difference_corrected=math.sqrt(max(0.0, diff ** 2 - (n1 ** 2 - n0 ** 2))), reference_noise=noise_D))
    return rows


def stability(jobs, refs):
    levels_cache = {}
    rows = []
    for j in jobs:
        if j.kind not in ("study", "open"):
            continue
        fo = Forest(j.out)
        names = fo.names
        r = dict(scene=j.scene, criterion=j.label, seed=j.seed, photons=fo.photons,
                 leaves=int(len(fo.leaf_patch)))
        if "floor" in names:
            floor = names.index("floor")
            r["floor_leaves"] = int(np.sum(fo.leaf_patch == floor))
        if "ceiling" in names:
            r["ceiling_leaves"] = int(np.sum(fo.leaf_patch == names.index("ceiling")))
        if j.scene == "scene1":
            _, _, floor, point = caustic_landmarks(fo.result)[0]
            r["caustic_x"], r["caustic_y"], r["caustic_z"] = (round(float(x), 3) for x in point)
            _, st = fo.result.locate([point], patches=[floor])
            s, t = st[0]
            for d in range(3, 9):
                v = fo.resolved_at(floor, s, t, d)
                r[f"caustic_d{d}_photons"] = v if v is not None else -1
            for name, p, lo, hi in dark_regions(fo.result):
                sel = fo.region_leaves(p, lo, hi)
                h = fo.leaf_hits[sel]
                r[f"{name}_leaves"] = int(sel.sum())
                r[f"{name}_hits_max"] = int(h.max()) if h.size else 0
                r[f"{name}_hits_median"] = float(np.median(h)) if h.size else 0
                r[f"{name}_below300"] = int(np.sum(h < 300))
                r[f"{name}_below4800"] = int(np.sum(h < 4800))
                r[f"{name}_depth_max"] = int(fo.leaf_depth[sel].max()) if h.size else 0
        if j.scene == "open-floor":
            u, tot = useless_splits(fo, open_floor_children_fn(fo.result), 30)
        else:
            key = refs[j.scene]
            if key not in levels_cache:
                levels_cache[key] = reference_levels(key)
            levels, D = levels_cache[key]
            u, tot = useless_splits(fo, ref_children_fn(levels, D), D - 3)
        r["useless_splits"], r["checked_splits"] = int(u), int(tot)
        r["useless_fraction"] = u / tot if tot else 0.0
        rows.append(r)
    # every row gets every column
    keys = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    for r in rows:
        for k in keys:
            r.setdefault(k, "")
    return rows


def peer_table(peer, peer_rows):
    rows = []
    for spec in peer:
        scene = spec["scene"]
        label = "peer-" + (spec.get("method", "") or "scene-default")
        for t, target in zip(spec["times"], spec["targets"]):
            for seed in sorted({r["seed"] for r in peer_rows if r["scene"] == scene and r["criterion"] == label}):
                rs = [r for r in peer_rows if r["scene"] == scene and r["seed"] == seed and r["criterion"] == label]
                secs = [r["seconds"] for r in rs]
                ph = [r["photons"] for r in rs]
                e_raw = interp_loglog(secs, [r["error_interpolated"] for r in rs], t)
                e_con = interp_loglog(secs, [r["error_constant"] for r in rs], t)
                n = rs[0]["reference_noise"]
                rows.append(dict(scene=scene, method=label[5:], seed=seed, seconds=t, target=target, photons=interp_loglog(secs, ph, t),
                                 error_constant=e_con, error_interpolated=e_raw, reference_noise=n,
                                 error_constant_corrected=corrected(e_con, n),
                                 error_interpolated_corrected=corrected(e_raw, n),
                                 rate=rs[-1]["photons"] / rs[-1]["seconds"]))
    return rows
