"""Independent Euler-Lagrange model of the arm (tests only): the thesis' 13 steps (3.6.4).

Pure numpy from the DH table of `raptor_description` and homogeneous box
inertias (3.40), no Pinocchio. Derivatives of D (Christoffel symbols) and of
the potential energy (G = dP/dq, 3.47) are taken by complex-step
differentiation, f'(q) = Im f(q + i h e_k) / h with h = 1e-30, which is exact
to machine precision (no subtractive cancellation), so comparisons hold to 1e-8.
"""

from __future__ import annotations

import numpy as np

from raptor_description.config import ArmConfig
from raptor_description.config import N_JOINTS as N
from raptor_description.dh import dh_transform

_H = 1e-30


class EulerLagrangeModel:
    """D(q), C(q, qd), G(q) of the arm built link by link from its Jacobians."""

    def __init__(self, cfg: ArmConfig) -> None:
        self.cfg = cfg
        self.gravity_vector = np.array(cfg.gravity)
        self.mass = np.array([link.mass for link in cfg.links])
        self.com = [np.array([*link.com, 1.0]) for link in cfg.links]
        self.inertia = [self._box_inertia(i) for i in range(N)]

    def _box_inertia(self, i: int) -> np.ndarray:
        """Step 9: inertia tensor of link i about its centre of mass, in frame i [kg m^2]."""
        link = self.cfg.links[i]
        b, c = self.cfg.box_cross_section
        m, length = link.mass, link.length
        along = m * (b * b + c * c) / 12.0
        across = m * (b * b + length * length) / 12.0  # square section: both transverse axes
        diag = {
            'x': (along, across, across),
            'y': (across, along, across),
            'z': (across, across, along),
        }
        return np.diag(diag[link.long_axis])

    def frames(self, q: np.ndarray) -> list[np.ndarray]:
        """Return T_0^0 .. T_0^6 from A_i (steps 1-2; q may be complex, for complex steps)."""
        t = [np.eye(4, dtype=complex)]
        for link, qi in zip(self.cfg.links, q):
            t.append(t[-1] @ dh_transform(link.dh, qi))
        return t

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Return D(q) = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i (steps 3-11)."""
        t = self.frames(np.asarray(q, dtype=complex))
        o = [ti[:3, 3] for ti in t]  # step 3: origins o_0..o_6
        z = [ti[:3, 2] for ti in t]  # step 4: z_0..z_6
        d = np.zeros((N, N), dtype=complex)
        for i in range(N):
            oc = (t[i + 1] @ self.com[i])[:3]
            jv = np.zeros((3, N), dtype=complex)
            jw = np.zeros((3, N), dtype=complex)
            for j in range(i + 1):
                jv[:, j] = np.cross(z[j], oc - o[j])  # steps 5-6, at the link's centre of mass
                jw[:, j] = z[j]  # step 7
            r = t[i + 1][:3, :3]  # step 8
            d += self.mass[i] * jv.T @ jv + jw.T @ r @ self.inertia[i] @ r.T @ jw  # step 10
        return d if np.iscomplexobj(q) else d.real  # step 11

    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        """dD/dq_k [k, :, :] by complex step."""
        q = np.asarray(q, dtype=float)
        out = np.empty((N, N, N))
        for k in range(N):
            dq = q.astype(complex)
            dq[k] += 1j * _H
            out[k] = self.mass_matrix(dq).imag / _H
        return out

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Return C (steps 12-13).

        c_ijk = 1/2 (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k), C_kj = sum_i c_ijk qd_i.
        """
        dd = self.mass_matrix_derivatives(q)  # dd[i, k, j] = dD_kj / dq_i
        # c[i, j, k] = 1/2 (dd[i, k, j] + dd[j, k, i] - dd[k, i, j])
        c = 0.5 * (
            np.einsum('ikj->ijk', dd) + np.einsum('jki->ijk', dd) - np.einsum('kij->ijk', dd)
        )
        return np.einsum('ijk,i->kj', c, np.asarray(qd, dtype=float))

    def potential_energy(self, q: np.ndarray) -> complex | float:
        """P(q) = -sum_i m_i g . o_ci [J], base origin as datum (complex-capable)."""
        t = self.frames(np.asarray(q, dtype=complex))
        p = -sum(
            m * (self.gravity_vector @ (t[i + 1] @ c)[:3])
            for i, (m, c) in enumerate(zip(self.mass, self.com))
        )
        return p if np.iscomplexobj(q) else p.real

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) = dP/dq [N m] (3.47), by complex step."""
        q = np.asarray(q, dtype=float)
        g = np.empty(N)
        for k in range(N):
            dq = q.astype(complex)
            dq[k] += 1j * _H
            g[k] = self.potential_energy(dq).imag / _H
        return g
