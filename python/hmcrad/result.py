"""Reading an hmcrad results file (docs/results-format.md), in the manner of OpenMC's StatePoint: every
fact comes from the file itself (patch geometry, order, areas, units), nothing is re-derived from the
scene text or the C++ code."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

RESULT_FILETYPE = "hmcrad-result"
CHECKPOINT_FILETYPE = "hmcrad-checkpoint"
FORMAT_VERSION = 2
PARALLELOGRAM, TRIANGLE = 0, 1  # /patches/kind
INTERIOR = 0  # /forest/role: 0 interior, 1 current (a leaf), 2 preview
KMAX_TREE_DEPTH = 30  # the descent's integer coordinates: s, t in units of 2^-30 (quadtree.hpp)
PROBE_TOLERANCE = 1e-4  # m: how far off a patch's plane and edges a probed point may lie (probe.hpp)


class FormatError(ValueError):
    """The file is not an hmcrad result this package reads; the message names the file and the fix."""


def file_format_version(path) -> int | None:
    """The format_version of an hmcrad file, None if there is no such file or attribute."""
    try:
        with h5py.File(path, "r") as f:
            return int(f.attrs["format_version"])
    except (OSError, KeyError):
        return None


def _text(v) -> str:
    return v.decode("utf-8") if isinstance(v, bytes) else str(v)


@dataclass(frozen=True)
class Patches:
    """The diffuse surfaces, in the order node and leaf `patch` indices refer to."""
    name: list[str]
    kind: np.ndarray         # (P,) PARALLELOGRAM or TRIANGLE
    origin: np.ndarray       # (P, 3) m
    edge_u: np.ndarray       # (P, 3) m
    edge_v: np.ndarray       # (P, 3) m
    reflectance: np.ndarray  # (P, 3)
    area: np.ndarray         # (P,) m^2

    def __len__(self) -> int:
        return len(self.name)

    def index(self, name: str) -> int:
        try:
            return self.name.index(name)
        except ValueError:
            raise KeyError(f"no patch named {name!r}; patches: {', '.join(self.name)}") from None

    def point(self, patch, s, t) -> np.ndarray:
        """World points origin + s edge_u + t edge_v (broadcasting over arrays of patch, s, t)."""
        patch, s, t = np.asarray(patch), np.asarray(s, float), np.asarray(t, float)
        return self.origin[patch] + s[..., None] * self.edge_u[patch] + t[..., None] * self.edge_v[patch]

    def normal(self) -> np.ndarray:
        n = np.cross(self.edge_u, self.edge_v)
        return n / np.linalg.norm(n, axis=1)[:, None]


@dataclass(frozen=True)
class Lights:
    """The area lights: each emits `power` (W per channel) from its front."""
    name: list[str]
    kind: np.ndarray    # (N,) PARALLELOGRAM or TRIANGLE
    origin: np.ndarray  # (N, 3) m
    edge_u: np.ndarray  # (N, 3) m
    edge_v: np.ndarray  # (N, 3) m
    area: np.ndarray    # (N,) m^2
    power: np.ndarray   # (N, 3) W

    def __len__(self) -> int:
        return len(self.name)


@dataclass(frozen=True)
class Spheres:
    """The clear smooth dielectric (glass) spheres: they refract and reflect light, and hold no tallies."""
    name: list[str]
    centre: np.ndarray  # (S, 3) m
    radius: np.ndarray  # (S,) m
    ior: np.ndarray     # (S,) index of refraction

    def __len__(self) -> int:
        return len(self.name)


@dataclass(frozen=True)
class Leaves:
    """The current leaves: the answer, one constant value per leaf."""
    node: np.ndarray               # (L,) node id in /forest
    patch: np.ndarray              # (L,)
    depth: np.ndarray              # (L,)
    bounds: np.ndarray             # (L, 4) s0, t0, s1, t1 on the patch
    corners: np.ndarray            # (L, 4, 3) m, world, counter-clockwise seen from the front; a triangle's 4th is NaN
    hits: np.ndarray               # (L,)
    irradiance: np.ndarray         # (L, 3) W/m^2
    irradiance_stderr: np.ndarray  # (L, 3) W/m^2
    radiosity: np.ndarray          # (L, 3) W/m^2
    radiosity_stderr: np.ndarray   # (L, 3) W/m^2

    def __len__(self) -> int:
        return len(self.patch)

    @property
    def centre(self) -> np.ndarray:
        """(L, 3) world centre of each leaf (the mean of its corners)."""
        return np.nanmean(self.corners, axis=1)

    @property
    def is_triangle(self) -> np.ndarray:
        return np.isnan(self.corners[:, 3, 0])


@dataclass(frozen=True)
class Mesh:
    """Triangles with per-vertex values: `Result.mesh()` the interpolated solution on shared vertices,
    `Result.leaf_mesh()` the constant one, each leaf its own vertices."""
    vertices: np.ndarray   # (V, 3) m
    triangles: np.ndarray  # (T, 3) vertex indices, counter-clockwise seen from the front
    radiosity: np.ndarray  # (V, 3) W/m^2
    irradiance: np.ndarray  # (V, 3) W/m^2
    leaf: np.ndarray       # (T,) the leaf each triangle belongs to (mesh(): the leaf whose fan holds it)
    patch: np.ndarray      # (T,)

    def __repr__(self) -> str:
        return f"Mesh({len(self.vertices)} vertices, {len(self.triangles)} triangles)"


@dataclass(frozen=True)
class Probe:
    """Values at world points; points on no surface have patch -1 and NaN values."""
    patch: np.ndarray              # (N,)
    leaf: np.ndarray               # (N,) index into Result.leaves, -1 if none
    irradiance: np.ndarray         # (N, 3) W/m^2
    irradiance_stderr: np.ndarray  # (N, 3)
    radiosity: np.ndarray          # (N, 3)


class Result:
    """An hmcrad results (or checkpoint) file of format version 2: `hmcrad.Result('scene1.h5')`."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no such results file")
        try:
            f = h5py.File(self.path, "r")
        except OSError as e:
            raise FormatError(f"{self.path}: not a readable HDF5 file ({e})") from None
        with f:
            self.filetype = _text(f.attrs.get("filetype", b""))
            if self.filetype not in (RESULT_FILETYPE, CHECKPOINT_FILETYPE):
                raise FormatError(f"{self.path}: not an hmcrad result (filetype {self.filetype!r})")
            self.format_version = int(f.attrs["format_version"])
            if self.format_version != FORMAT_VERSION:
                raise FormatError(f"{self.path}: format version {self.format_version}; this package reads version "
                                  f"{FORMAT_VERSION}: run the scene again with this hmcrad (docs/results-format.md)")
            self.run = {k: (_text(v) if isinstance(v, (bytes, str)) else v.item() if hasattr(v, "item") else v)
                        for k, v in f["run"].attrs.items()}
            self.provenance = {k: _decode(v) for k, v in f["provenance"].attrs.items()}
            self.provenance["hosts"] = [_text(h) for h in f["provenance/hosts"][()]]
            self.scene_text = _text(f["scene/text"][()])
            p = f["patches"]
            self.patches = Patches(name=[_text(n) for n in p["name"][()]], kind=p["kind"][()],
                                   origin=p["origin"][()], edge_u=p["edge_u"][()], edge_v=p["edge_v"][()],
                                   reflectance=p["reflectance"][()], area=p["area"][()])
            g = f["lights"]
            self.lights = Lights(name=[_text(n) for n in g["name"][()]],
                                 **{k: g[k][()] for k in Lights.__dataclass_fields__ if k != "name"})
            # None: a version 2 file written before /spheres was added (docs/results-format.md, "Versions").
            self.spheres = None
            if "spheres" in f:
                g = f["spheres"]
                self.spheres = Spheres(name=[_text(n) for n in g["name"][()]], centre=g["centre"][()].reshape(-1, 3),
                                       radius=g["radius"][()], ior=g["ior"][()])
            lv = f["leaves"]
            fields = {k: lv[k][()] for k in Leaves.__dataclass_fields__ if k != "corners"}
            self.leaves = Leaves(corners=lv["corners"][()].reshape(-1, 4, 3), **fields)
            h = f["history"]
            self.history = {k: h[k][()] for k in h} if "photons" in h else {}
            if self.history:
                self.history["seconds"] = f["provenance/epoch_seconds"][()]
            self.units = {f"{g}/{k}": _text(d.attrs["units"]) for g in ("patches", "lights", "spheres", "leaves", "mesh", "history") if g in f
                          for k, d in f[g].items() if "units" in d.attrs}

    @property
    def photons(self) -> int:
        return int(self.run["photons_done"])

    def __repr__(self) -> str:
        return (f"Result({str(self.path)!r}: {self.run['method']}, {self.photons} photons, {len(self.patches)} patches, "
                f"{len(self.leaves)} leaves)")

    def mesh(self) -> Mesh:
        """The program's interpolated solution (/mesh): per patch the T-vertex-free triangulation of its
        leaves (docs/triangulation.md), each vertex shared by the triangles that meet there and valued as
        `hmcrad render --interpolate` and `export --interpolate` value it."""
        with h5py.File(self.path, "r") as f:
            if "mesh" not in f:
                why = "a checkpoint" if self.filetype == CHECKPOINT_FILETYPE else "written before /mesh was added"
                raise FormatError(f"{self.path}: no /mesh group ({why}); leaf_mesh() gives the constant solution, or "
                                  "finish the run with this hmcrad for the interpolated one")
            g = f["mesh"]
            return Mesh(vertices=g["vertices"][()].reshape(-1, 3), triangles=g["triangles"][()].reshape(-1, 3).astype(np.int64),
                        radiosity=g["radiosity"][()].reshape(-1, 3), irradiance=g["irradiance"][()].reshape(-1, 3),
                        leaf=g["leaf"][()].astype(np.int64), patch=g["patch"][()].astype(np.int64))

    def leaf_mesh(self) -> Mesh:
        """The constant solution as triangles: each leaf's corners, a quad as two triangles."""
        lv = self.leaves
        n = len(lv)
        vertices = lv.corners.reshape(-1, 3)
        base = 4 * np.arange(n)
        quads = ~lv.is_triangle
        first = np.stack([base, base + 1, base + 2], axis=1)
        second = np.stack([base, base + 2, base + 3], axis=1)[quads]
        triangles = np.concatenate([first, second])
        leaf = np.concatenate([np.arange(n), np.arange(n)[quads]])
        used = np.zeros(len(vertices), bool)
        used[triangles.ravel()] = True
        remap = np.cumsum(used) - 1  # drop the NaN fourth corners of triangles
        return Mesh(vertices=vertices[used], triangles=remap[triangles], radiosity=np.repeat(lv.radiosity, 4, 0)[used],
                    irradiance=np.repeat(lv.irradiance, 4, 0)[used], leaf=leaf, patch=lv.patch[leaf])

    def locate(self, points, patches=None, tolerance: float = PROBE_TOLERANCE):
        """Where world points (N, 3) lie, by `hmcrad probe`'s rule (src/probe.cpp, find_patch): (patch (N,),
        st (N, 2)). A point lies on a patch within `tolerance` m of its plane and of its edges; among
        those, the nearest plane wins, then the front side, then the lower index; (s, t) is then clamped
        onto the patch. -1 and NaN where on none of `patches` (default all)."""
        pts = np.atleast_2d(np.asarray(points, float))
        patch = np.full(len(pts), -1)
        out = np.full((len(pts), 2), np.nan)
        chunk = max(1, (1 << 21) // max(1, len(self.patches)))  # bounds the (points x patches) work arrays
        for i in range(0, len(pts), chunk):
            patch[i:i + chunk], out[i:i + chunk] = self._locate_chunk(pts[i:i + chunk], patches, tolerance)
        return patch, out

    def _locate_chunk(self, pts, patches, tolerance):
        P = self.patches
        u, v = P.edge_u, P.edge_v
        nrm = P.normal()
        r = pts[:, None, :] - P.origin[None]
        dist = np.einsum("npj,pj->np", r, nrm)
        # (s, t): the Gram system of the two edges, as the program solves it
        a, b, c = (u * u).sum(1), (u * v).sum(1), (v * v).sum(1)
        ru, rv = np.einsum("npj,pj->np", r, u), np.einsum("npj,pj->np", r, v)
        det = a * c - b * b
        s, t = (c * ru - b * rv) / det, (a * rv - b * ru) / det
        es, et = tolerance / np.sqrt(a), tolerance / np.sqrt(c)
        ok = (np.abs(dist) <= tolerance) & (s >= -es) & (s <= 1 + es) & (t >= -et) & (t <= 1 + et)
        tri = P.kind == TRIANGLE
        ok &= ~tri[None] | (s + t <= 1 + es + et)
        if patches is not None:
            allowed = np.zeros(len(P), bool)
            allowed[list(patches)] = True
            ok &= allowed[None]
        # nearest plane, then front side, then lowest index: lexicographic keys, argmin takes the first
        key = np.where(ok, np.abs(dist), np.inf)
        best_d = key.min(axis=1, keepdims=True)
        tie = ok & (key == best_d)
        pref = np.where(tie, np.where(dist >= 0, 0, 1), 2)
        first = np.argmin(pref, axis=1)
        rows = np.arange(len(pts))
        found = ok[rows, first]
        patch = np.where(found, first, -1)
        ss, tt = np.clip(np.nan_to_num(s[rows, first]), 0, 1), np.clip(np.nan_to_num(t[rows, first]), 0, 1)
        fold = found & tri[first] & (ss + tt > 1)  # Shape::clamp: onto the hypotenuse
        k = 1 / np.where(fold, ss + tt, 1)
        ss = np.where(fold, ss * k, ss)
        tt = np.where(fold, 1 - ss, tt)
        st = np.where(found[:, None], np.stack([ss, tt], axis=1), np.nan)
        return patch, st

    def probe(self, points, tolerance: float = PROBE_TOLERANCE) -> Probe:
        """The constant (per-leaf) values at world points (N, 3), as `hmcrad probe` gives them: each
        point's patch as `locate` finds it, then its leaf by descending the forest, all points at once."""
        patch, st = self.locate(points, tolerance=tolerance)
        leaf = np.full(len(patch), -1)
        on = patch >= 0
        leaf[on] = self.leaf_at(patch[on], st[on, 0], st[on, 1])
        ok = leaf >= 0

        def take(a):
            out = np.full((len(patch), 3), np.nan)
            out[ok] = a[leaf[ok]]
            return out
        return Probe(patch=patch, leaf=leaf, irradiance=take(self.leaves.irradiance),
                     irradiance_stderr=take(self.leaves.irradiance_stderr), radiosity=take(self.leaves.radiosity))

    def leaf_at(self, patch, s, t) -> np.ndarray:
        """The leaf (index into `leaves`) holding each (patch, s, t), arrays of one length: the program's
        descent (include/hmcrad/quadtree.hpp, `descend`) from each patch's root through the interior
        nodes, in the same 2^-30 integer coordinates, so a point on an edge between leaves goes where
        the program sends it."""
        first_child, role, cell, root_of_patch, leaf_of_node = self._forest()
        patch = np.asarray(patch, np.int64)
        one = np.int64(1) << KMAX_TREE_DEPTH

        def fixed(x):
            x = np.asarray(x, float)
            f = np.where(x >= 1.0, one, np.floor(np.where(x >= 0, x, 0) * float(one))).astype(np.int64)
            return np.where(x >= 0, f, 0)  # also NaN
        S, T = fixed(s), fixed(t)
        node = root_of_patch[patch]
        square = cell[node] == 0
        S = np.where(square, np.minimum(S, one - 1), S)
        T = np.where(square, np.minimum(T, one - 1), np.minimum(T, one - S))
        for level in range(KMAX_TREE_DEPTH):
            go = role[node] == INTERIOR
            if not go.any():
                break
            bit = KMAX_TREE_DEPTH - 1 - level
            h = np.int64(1) << bit
            quad = ((S >> bit) & 1) | (((T >> bit) & 1) << 1)
            c1, c2 = S >= h, T >= h
            c0 = S + T < h
            tri_child = np.where(c1, 1, np.where(c2, 2, np.where(c0, 0, 3)))
            tri_go = go & ~square
            S_new = np.where(c1, S - h, np.where(c2, S, np.where(c0, S, h - S)))
            T_new = np.where(c1, T, np.where(c2, T - h, np.where(c0, T, h - T)))
            S, T = np.where(tri_go, S_new, S), np.where(tri_go, T_new, T)
            child = np.where(square, quad, tri_child)
            node = np.where(go, first_child[node] + child, node)
        return leaf_of_node[node]

    def _forest(self):
        """The forest arrays the descent needs, read once: first_child, role, cell, each patch's root,
        and each node's row in /leaves (-1 if it is not a leaf)."""
        if getattr(self, "_forest_cache", None) is None:
            with h5py.File(self.path, "r") as f:
                g = f["forest"]
                first_child, role, cell = (g[k][()].astype(np.int64) for k in ("first_child", "role", "cell"))
                parent, patch = g["parent"][()], g["patch"][()]
            roots = np.flatnonzero(parent < 0)
            root_of_patch = np.full(len(self.patches), -1, np.int64)
            root_of_patch[patch[roots]] = roots
            leaf_of_node = np.full(len(first_child), -1, np.int64)
            leaf_of_node[self.leaves.node] = np.arange(len(self.leaves))
            object.__setattr__(self, "_forest_cache", (first_child, role, cell, root_of_patch, leaf_of_node))
        return self._forest_cache

    def cast(self, origins, directions, exclude=()):
        """The first patch each ray origin + l direction (l > 0) meets, from either side: (patch (N,),
        st (N, 2), l (N,)); -1, NaN and inf where a ray meets none. Patches in `exclude` are skipped;
        spheres and lights are not obstacles."""
        o = np.atleast_2d(np.asarray(origins, float))
        d = np.broadcast_to(np.atleast_2d(np.asarray(directions, float)), o.shape)
        P = self.patches
        n, p = len(o), len(P)
        # origin + s edge_u + t edge_v = o + l d, solved for (s, t, l) per ray and patch
        m = np.empty((n, p, 3, 3))
        m[:, :, :, 0] = P.edge_u[None]
        m[:, :, :, 1] = P.edge_v[None]
        m[:, :, :, 2] = -d[:, None, :]
        det = np.linalg.det(m)
        scale = np.linalg.norm(np.cross(P.edge_u, P.edge_v), axis=1)[None] * np.linalg.norm(d, axis=1)[:, None]
        parallel = np.abs(det) <= 1e-12 * scale
        m[parallel] = np.eye(3)
        stl = np.linalg.solve(m, (o[:, None, :] - P.origin[None])[..., None])[..., 0]
        s, t, dist = stl[..., 0], stl[..., 1], stl[..., 2]
        e = 1e-9
        tri = (P.kind == TRIANGLE)[None]
        hit = ~parallel & (dist > e) & (s >= -e) & (t >= -e) & np.where(tri, s + t <= 1 + e, (s <= 1 + e) & (t <= 1 + e))
        hit[:, list(exclude)] = False
        dist = np.where(hit, dist, np.inf)
        first = np.argmin(dist, axis=1)
        rows = np.arange(n)
        found = np.isfinite(dist[rows, first])
        patch = np.where(found, first, -1)
        st = np.where(found[:, None], stl[rows, first, :2], np.nan)
        return patch, st, dist[rows, first]

    def _patch_coordinates(self, pts: np.ndarray) -> np.ndarray:
        """(s, t, signed height) of every point against every patch frame."""
        P = self.patches
        nrm = P.normal()
        frame = np.stack([P.edge_u, P.edge_v, nrm], axis=2)  # (P, 3, 3): columns edge_u, edge_v, normal
        inv = np.linalg.inv(frame)
        d = pts[:, None, :] - P.origin[None, :, :]
        return np.einsum("pij,npj->npi", inv, d)


def _decode(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if hasattr(v, "item") and getattr(v, "shape", None) == ():
        return v.item()
    return v
