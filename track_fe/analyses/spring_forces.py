"""Peak forces of the FE track's pads and ballast springs near the loaded wheels (:class:`SpringForcePeaks`),
recorded by :func:`track_fe.analyses.recorded.run_recorded` into ``summary["peak_spring_force_N"]``."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

__all__ = ["SpringForcePeaks"]


class SpringForcePeaks:
    """Running peak of the absolute forces (N) in the pads and ballast springs near the loaded wheels.

    Force of spring e in its own frame (xi longitudinal, eta lateral, zeta vertical, ``mesh.spring_A_W``):
    ``f_e = k_e (A_e^T (u_j - u_i)) + c_e (A_e^T (v_j - v_i))`` (translational part of the element of
    :func:`track_fe.elements.matrices.spring_damper_matrices`, u and v the nodal displacements and velocities). At every
    recorded step only the springs whose first node lies within ``margin`` m (centreline arc length) of the loaded
    wheels' rail arc lengths are evaluated: the loads act there (``margin`` covers the rail-versus-centreline
    arc-length offset of curves, ~0.9 m per 300 m of R = 300 m curve, and the load spreading over a few sleepers).
    """

    #: spring types probed (track_fe.mesh.track_mesh.ELEMENT_TYPES)
    TYPES: ClassVar[dict[int, str]] = {2: "pad", 3: "ballast_below", 4: "ballast_between"}

    def __init__(self, model, margin: float = 10.0):
        mesh = model.mesh
        ids = np.flatnonzero(np.isin(mesh.spring_type, list(self.TYPES)))
        nodes = mesh.spring_nodes[ids]
        order = np.argsort(mesh.node_s[nodes[:, 0]], kind="stable")
        self.ids, nodes = ids[order], nodes[order]
        self.s = mesh.node_s[nodes[:, 0]]
        self.di, self.dj = model.dof_map[nodes[:, 0], :3], model.dof_map[nodes[:, 1], :3]
        self.A = mesh.spring_A_W[self.ids]
        self.k, self.c = mesh.spring_k[self.ids, :3], mesh.spring_c[self.ids, :3]
        self.type = mesh.spring_type[self.ids]
        self.margin = float(margin)
        self.peak = np.zeros((self.ids.size, 3))

    @staticmethod
    def _take(x: np.ndarray, d: np.ndarray) -> np.ndarray:
        return np.where(d >= 0, x[np.maximum(d, 0)], 0.0)

    def record(self, state, s_loaded: np.ndarray) -> None:
        """Update the peaks from ``state`` (u, v over the free DOFs) for wheels at rail arc lengths ``s_loaded``
        (m, NaN for unloaded wheels)."""
        s = np.asarray(s_loaded, float)
        s = s[np.isfinite(s)]
        if not s.size:
            return
        a = int(np.searchsorted(self.s, s.min() - self.margin, side="left"))
        b = int(np.searchsorted(self.s, s.max() + self.margin, side="right"))
        if b <= a:
            return
        sl = slice(a, b)
        du = self._take(state.u, self.dj[sl]) - self._take(state.u, self.di[sl])
        dv = self._take(state.v, self.dj[sl]) - self._take(state.v, self.di[sl])
        A = self.A[sl]
        f = self.k[sl] * np.einsum("nji,nj->ni", A, du) + self.c[sl] * np.einsum("nji,nj->ni", A, dv)
        np.maximum(self.peak[sl], np.abs(f), out=self.peak[sl])

    def summary(self) -> dict:
        """Per spring type: the largest longitudinal, lateral and vertical force (N) and where (m) it was."""
        out = {}
        for code, name in self.TYPES.items():
            m = self.type == code
            if not m.any():
                continue
            entry = {}
            for j, axis in enumerate(("longitudinal", "lateral", "vertical")):
                i = int(np.argmax(np.where(m, self.peak[:, j], -1.0)))
                entry[axis] = float(self.peak[i, j])
                entry[f"{axis}_s_m"] = float(self.s[i])
            out[name] = entry
        return out
