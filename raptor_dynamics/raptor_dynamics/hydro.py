"""Underwater effects on each link as Pinocchio external forces (pure core).

- Buoyancy: rho V_i g upward, applied at the link's volume centre. The links are
  of uniform density in the YAML, so the volume centre is the centre of mass
  (the inertia lever of the Pinocchio link).
- Quadratic drag: f = -1/2 rho Cd_i A_i |v_n| v_n, v_n the velocity of the volume
  centre normal to the link's long axis, A_i = box width x link length
  (`raptor_description/config/raptor.yaml`, `water`). Added mass is not modelled.

Forces are returned per joint in the joint's local frame, as `pin.aba` and
`pin.rnea` take them (`fext[0]` is the universe).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from raptor_description.config import ArmConfig
from raptor_description.dh import dh_fixed

_AXES = {'x': np.array([1.0, 0.0, 0.0]), 'y': np.array([0.0, 1.0, 0.0]), 'z': np.array([0.0, 0.0, 1.0])}


class Hydrodynamics:
    """Buoyancy and drag of the six links for a Pinocchio model built from `cfg`."""

    def __init__(self, model: pin.Model, cfg: ArmConfig) -> None:
        w = cfg.water
        g = np.array(cfg.gravity)
        self.density = w.density
        self.buoyancy_world = [-w.density * vol * g for vol in w.displaced_volume]
        self.centre = [model.inertias[i + 1].lever.copy() for i in range(len(cfg.links))]
        self.axis = [dh_fixed(link.dh)[:3, :3] @ _AXES[link.long_axis] for link in cfg.links]
        width = cfg.box_cross_section[0]
        self.drag_gain = [0.5 * w.density * cd * width * link.length
                          for cd, link in zip(w.drag_coefficient, cfg.links)]
        self.net_mass = np.array([link.mass - w.density * vol
                                  for link, vol in zip(cfg.links, w.displaced_volume)])

    def buoyancy(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> pin.StdVec_Force:
        """Buoyancy forces in the local joint frames at q (runs forward kinematics)."""
        pin.forwardKinematics(model, data, q)
        fext = pin.StdVec_Force()
        fext.append(pin.Force.Zero())
        for i, (fb, c) in enumerate(zip(self.buoyancy_world, self.centre)):
            f = data.oMi[i + 1].rotation.T @ fb
            fext.append(pin.Force(f, np.cross(c, f)))
        return fext

    def forces(self, model: pin.Model, data: pin.Data, q: np.ndarray, qd: np.ndarray) -> pin.StdVec_Force:
        """Buoyancy plus drag in the local joint frames at (q, qd)."""
        pin.forwardKinematics(model, data, q, qd)
        fext = pin.StdVec_Force()
        fext.append(pin.Force.Zero())
        for i, (fb, c, a, k) in enumerate(zip(self.buoyancy_world, self.centre, self.axis, self.drag_gain)):
            f = data.oMi[i + 1].rotation.T @ fb
            vel = data.v[i + 1]
            vc = vel.linear + np.cross(vel.angular, c)
            vn = vc - (vc @ a) * a
            f = f - k * np.linalg.norm(vn) * vn
            fext.append(pin.Force(f, np.cross(c, f)))
        return fext

    def potential_energy(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> float:
        """Potential of the buoyancy forces [J] (-sum f_b . c_world), base origin as datum."""
        pin.forwardKinematics(model, data, q)
        return -sum(float(fb @ data.oMi[i + 1].act(c))
                    for i, (fb, c) in enumerate(zip(self.buoyancy_world, self.centre)))
