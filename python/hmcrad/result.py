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
    """Triangles with per-vertex values, each leaf its own vertices (the constant solution as drawn)."""
    vertices: np.ndarray   # (V, 3) m
    triangles: np.ndarray  # (T, 3) vertex indices, counter-clockwise seen from the front
    radiosity: np.ndarray  # (V, 3) W/m^2
    irradiance: np.ndarray  # (V, 3) W/m^2
    leaf: np.ndarray       # (T,) the leaf each triangle belongs to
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
            lv = f["leaves"]
            fields = {k: lv[k][()] for k in Leaves.__dataclass_fields__ if k != "corners"}
            self.leaves = Leaves(corners=lv["corners"][()].reshape(-1, 4, 3), **fields)
            h = f["history"]
            self.history = {k: h[k][()] for k in h} if "photons" in h else {}
            if self.history:
                self.history["seconds"] = f["provenance/epoch_seconds"][()]
            self.units = {f"{g}/{k}": _text(d.attrs["units"]) for g in ("patches", "leaves", "history")
                          for k, d in f[g].items() if "units" in d.attrs}

    @property
    def photons(self) -> int:
        return int(self.run["photons_done"])

    def __repr__(self) -> str:
        return (f"Result({str(self.path)!r}: {self.run['method']}, {self.photons} photons, {len(self.patches)} patches, "
                f"{len(self.leaves)} leaves)")

    def mesh(self) -> Mesh:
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

    def locate(self, points, patches=None, tolerance: float = 1e-6):
        """Where world points (N, 3) lie: (patch (N,), st (N, 2)). A point lies on a patch when it is within
        `tolerance` m of its plane and inside its shape; -1 and NaN where on none of `patches` (default
        all; the first in order wins where surfaces meet)."""
        pts = np.atleast_2d(np.asarray(points, float))
        st = self._patch_coordinates(pts)  # (N, P, 3): s, t, height
        s, t, h = st[..., 0], st[..., 1], st[..., 2]
        e = 1e-9
        inside = (s >= -e) & (t >= -e) & (np.abs(h) <= tolerance)
        tri = self.patches.kind == TRIANGLE
        inside &= np.where(tri[None, :], s + t <= 1 + e, (s <= 1 + e) & (t <= 1 + e))
        if patches is not None:
            allowed = np.zeros(len(self.patches), bool)
            allowed[list(patches)] = True
            inside &= allowed[None, :]
        patch = np.where(inside.any(axis=1), np.argmax(inside, axis=1), -1)
        rows = np.arange(len(pts))
        out = np.full((len(pts), 2), np.nan)
        on = patch >= 0
        out[on] = st[rows[on], patch[on], :2]
        return patch, out

    def probe(self, points, tolerance: float = 1e-6) -> Probe:
        """The constant (per-leaf) values at world points (N, 3): each point's patch as `locate` finds it,
        and the leaf whose corners enclose it."""
        patch, st = self.locate(points, tolerance=tolerance)
        n = len(patch)
        leaf = np.full(n, -1)
        for i in np.flatnonzero(patch >= 0):
            leaf[i] = self._leaf_at(int(patch[i]), st[i, 0], st[i, 1])
        ok = leaf >= 0
        def take(a):
            out = np.full((n, 3), np.nan)
            out[ok] = a[leaf[ok]]
            return out
        return Probe(patch=patch, leaf=leaf, irradiance=take(self.leaves.irradiance),
                     irradiance_stderr=take(self.leaves.irradiance_stderr), radiosity=take(self.leaves.radiosity))

    def _patch_coordinates(self, pts: np.ndarray) -> np.ndarray:
        """(s, t, signed height) of every point against every patch frame."""
        P = self.patches
        nrm = P.normal()
        frame = np.stack([P.edge_u, P.edge_v, nrm], axis=2)  # (P, 3, 3): columns edge_u, edge_v, normal
        inv = np.linalg.inv(frame)
        d = pts[:, None, :] - P.origin[None, :, :]
        return np.einsum("pij,npj->npi", inv, d)

    def _leaf_at(self, patch: int, s: float, t: float) -> int:
        """The leaf of `patch` whose corners (in the patch's s, t) enclose (s, t); on a shared edge the
        first found."""
        idx = np.flatnonzero(self.leaves.patch == patch)
        corners = self.leaves.corners[idx]
        st = self._patch_coordinates(corners.reshape(-1, 3))[:, patch, :2].reshape(len(idx), 4, 2)
        q = np.array([s, t])
        e = 1e-9
        inside = np.ones(len(idx), bool)
        for k in range(4):
            a, b = st[:, k], st[:, (k + 1) % 4]
            valid = ~np.isnan(b[:, 0])
            b = np.where(valid[:, None], b, st[:, 0])  # a triangle's third edge closes at its first corner
            skip = np.isnan(a[:, 0])
            cross = (b[:, 0] - a[:, 0]) * (q[1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (q[0] - a[:, 0])
            inside &= skip | (cross >= -e)
        found = np.flatnonzero(inside)
        return int(idx[found[0]]) if found.size else -1


def _decode(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if hasattr(v, "item") and getattr(v, "shape", None) == ():
        return v.item()
    return v
