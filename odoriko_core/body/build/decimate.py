"""An edge-collapse decimator that coarsens the half mesh to each part's target edge length."""

from __future__ import annotations

import heapq
from collections.abc import Sequence

import numpy as np

from odoriko_core.body.build.surface import Vec


def _cross(a: Vec, b: Vec, c: Vec) -> Vec:
    """(b - a) x (c - a) in plain floats: the decimation loop is too fine-grained for numpy."""
    ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    vx, vy, vz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    return (uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx)


def _dist2(a: Vec, b: Vec) -> float:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2


def _quality(a: Vec, b: Vec, c: Vec) -> float:
    """4*sqrt(3)*area / sum of squared edges: 1 for an equilateral triangle, 0 for a degenerate one."""
    n = _cross(a, b, c)
    area2 = (n[0] ** 2 + n[1] ** 2 + n[2] ** 2) ** 0.5
    return 2.0 * 3.0**0.5 * area2 / max(_dist2(a, b) + _dist2(b, c) + _dist2(c, a), 1e-30)


def _edge_set(faces: Sequence[Sequence[int]]) -> set[tuple[int, int]]:
    return {(min(p, q), max(p, q)) for f in faces for p, q in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}


class _Decimator:
    """Greedy shortest-edge collapse of a half mesh whose boundary lies on x = 0.

    Edges shorter than 0.8 of the local target length are collapsed, shortest (relative) first, unless
    the collapse would break the manifold (link condition), pinch the boundary or join two boundary
    vertices by an inner edge (the mirror would then share it among four faces), flip or sliver a
    face, or make an edge longer than 1.4 targets. Boundary vertices stay on x = 0.
    """

    def __init__(self, verts: np.ndarray, faces: np.ndarray, boundary: np.ndarray, target: np.ndarray):
        self.pos: list[Vec] = [tuple(p) for p in verts.tolist()]
        self.faces: list[list[int]] = faces.tolist()
        self.face_alive = [True] * len(faces)
        self.boundary: list[bool] = boundary.tolist()
        self.target: list[float] = target.tolist()
        self.alive = [True] * len(verts)
        self.version = [0] * len(verts)
        self.vf: list[set[int]] = [set() for _ in range(len(verts))]
        for index, face in enumerate(self.faces):
            for v in face:
                self.vf[v].add(index)
        self.heap: list[tuple[float, int, int, int, int]] = []
        for a, b in sorted(_edge_set(self.faces)):
            self._push(a, b)

    def neighbours(self, v: int) -> set[int]:
        out = {w for f in self.vf[v] for w in self.faces[f]}
        out.discard(v)
        return out

    def _push(self, a: int, b: int) -> None:
        cost = _dist2(self.pos[a], self.pos[b]) ** 0.5 / min(self.target[a], self.target[b])
        if cost < 0.8:
            heapq.heappush(self.heap, (cost, min(a, b), max(a, b), self.version[a], self.version[b]))

    def _try_collapse(self, u: int, v: int) -> bool:
        shared = self.vf[u] & self.vf[v]
        interior = len(shared) == 2
        bu, bv = self.boundary[u], self.boundary[v]
        if len(shared) not in (1, 2) or (interior and bu and bv) or (not interior and not (bu and bv)):
            return False
        nu, nv = self.neighbours(u), self.neighbours(v)
        opposite = {w for f in shared for w in self.faces[f]} - {u, v}
        if nu & nv != opposite:
            return False
        if any(len(self.neighbours(w)) <= (2 if self.boundary[w] else 3) for w in opposite):
            return False
        if bu != bv:
            keep, drop = (u, v) if bu else (v, u)
            point = self.pos[keep]
        else:
            keep, drop = u, v
            a, b = self.pos[u], self.pos[v]
            point = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))
        n_keep, n_drop = (nu, nv) if keep == u else (nv, nu)
        moved = n_drop - n_keep - {keep}
        inner_edge_to_boundary = any(self.boundary[w] and len(self.vf[drop] & self.vf[w]) == 2 for w in moved)
        if self.boundary[keep] and inner_edge_to_boundary:
            return False  # a chord between two boundary vertices would pinch the mirrored mesh
        limit2 = (1.4 * min(self.target[u], self.target[v])) ** 2
        px, py, pz = point
        for w in (nu | nv) - {u, v}:
            q = self.pos[w]
            if (q[0] - px) ** 2 + (q[1] - py) ** 2 + (q[2] - pz) ** 2 > limit2:
                return False
        for f in (self.vf[u] | self.vf[v]) - shared:
            corners = [self.pos[w] for w in self.faces[f]]
            bx, by, bz = _cross(*corners)
            corners = [point if w in (u, v) else self.pos[w] for w in self.faces[f]]
            ax, ay, az = _cross(*corners)
            area2 = ax * ax + ay * ay + az * az
            if bx * ax + by * ay + bz * az <= 0.3 * ((bx * bx + by * by + bz * bz) * area2) ** 0.5:
                return False
            c0, c1, c2 = corners
            edges = _dist2(c0, c1) + _dist2(c1, c2) + _dist2(c2, c0)
            if 2.0 * 3.0**0.5 * area2**0.5 < 0.15 * edges:  # quality below 0.15
                return False
        for f in shared:
            self.face_alive[f] = False
            for w in self.faces[f]:
                self.vf[w].discard(f)
        for f in self.vf[drop]:
            self.faces[f] = [keep if w == drop else w for w in self.faces[f]]
            self.vf[keep].add(f)
        self.vf[drop] = set()
        self.alive[drop] = False
        self.pos[keep] = point
        self.target[keep] = min(self.target[u], self.target[v])
        self.version[keep] += 1
        for w in sorted(self.neighbours(keep)):
            self._push(keep, w)
        return True

    def collapse(self) -> None:
        while self.heap:
            _, a, b, va, vb = heapq.heappop(self.heap)
            if self.alive[a] and self.alive[b] and self.version[a] == va and self.version[b] == vb:
                self._try_collapse(a, b)

    def _try_flip(self, a: int, b: int) -> bool:
        """Flip edge ab to cd when that raises the worse triangle's quality (and nothing folds)."""
        shared = sorted(self.vf[a] & self.vf[b])
        if len(shared) != 2:
            return False
        f1, f2 = shared
        face = self.faces[f1]
        i = face.index(a)
        if face[(i + 1) % 3] != b:
            a, b = b, a
        c = next(w for w in self.faces[f1] if w not in (a, b))
        d = next(w for w in self.faces[f2] if w not in (a, b))
        if c == d or d in self.neighbours(c) or (self.boundary[c] and self.boundary[d]):
            return False
        pa, pb, pc, pd = self.pos[a], self.pos[b], self.pos[c], self.pos[d]
        before = min(_quality(pa, pb, pc), _quality(pb, pa, pd))
        after = min(_quality(pc, pa, pd), _quality(pd, pb, pc))
        if after <= before + 0.02:
            return False
        n1, n2 = _cross(pa, pb, pc), _cross(pb, pa, pd)
        m1, m2 = _cross(pc, pa, pd), _cross(pd, pb, pc)
        ref = (n1[0] + n2[0], n1[1] + n2[1], n1[2] + n2[2])
        for m in (m1, m2):
            dot = m[0] * ref[0] + m[1] * ref[1] + m[2] * ref[2]
            if dot <= 0.8 * (sum(x * x for x in m) * sum(x * x for x in ref)) ** 0.5:
                return False
        self.faces[f1], self.faces[f2] = [c, a, d], [d, b, c]
        self.vf[a].discard(f2)
        self.vf[b].discard(f1)
        self.vf[c].add(f2)
        self.vf[d].add(f1)
        return True

    def flip(self, passes: int = 6) -> None:
        """Passes of quality-improving flips; after the first, only around the last pass's flips."""
        touched = [v for v, ok in enumerate(self.alive) if ok]
        for _ in range(passes):
            edges = sorted({(min(v, w), max(v, w)) for v in touched for w in self.neighbours(v)})
            touched_set: set[int] = set()
            for a, b in edges:
                if self._try_flip(a, b):
                    touched_set.update(w for f in self.vf[a] | self.vf[b] for w in self.faces[f])
            if not touched_set:
                return
            touched = sorted(touched_set)

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        used = np.flatnonzero(self.alive)
        remap = np.full(len(self.pos), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        faces = np.array([f for f, ok in zip(self.faces, self.face_alive, strict=True) if ok], dtype=np.int64)
        return np.array(self.pos)[used], remap[faces], np.array(self.boundary)[used]


def decimate_half(
    verts: np.ndarray, faces: np.ndarray, boundary: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coarsen the half mesh to the per-vertex target edge length, then flip edges for better
    triangles (see `_Decimator`)."""
    decimator = _Decimator(verts, faces, boundary, target)
    decimator.collapse()
    decimator.flip()
    return decimator.result()
