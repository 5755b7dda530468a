"""Keep-out volumes and the arm's collision geometry.

YAML loading and distance queries (pure core).

- `load_keep_out(path)`: the volumes of a keep-out YAML (top-level key `keep_out`, a list of
  entries: name, type box | sphere | cylinder | half_space, frame raptor_base,
  pose {xyz [m], rpy [rad]}, size [m] | radius [m] | length [m]). A bad file raises
  `KeepOutError` naming the entry and the field. The default file is
  raptor_description's config/keep_out.yaml.
- `KeepOut`: a Pinocchio GeometryModel with coal shapes: every link's box from the
  generated URDF (the 127 mm square section by the link length), one more box of the
  same section for the massless tool length on link 6 (flange side of link 6's box up
  to the flange, `raptor_tool`), and the volumes fixed to the base. Pairs: every link
  against every volume, and every two links whose joints are not adjacent (|i - j| >= 2)
  but those of `EXEMPT_SELF_PAIRS`.
  `query(q, within)` runs `pinocchio.computeDistances` (coal GJK/EPA, signed distance),
  returns the closest pair exactly and, with witness points and normals, every pair
  within `within` metres.

Computing every pair and reading each result from Python is the expensive part of a step
(`benchmarks/bench_keep_out.py` times both ways, `keep_out.json`). So a pair is computed only
when its distance may have fallen to `within` (or to the closest found): its last distance
minus a Lipschitz bound of the joint motion since (no point of a link moves further than
`lever` m per rad of any joint, over the 1-norm path length of the queried configurations).
Units: m, rad; every frame is raptor_base.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Sequence

import coal
import numpy as np
import pinocchio as pin
import yaml

from raptor_description import yaml_numbers
from raptor_description.paths import share_file
from raptor_description.ros.params import ParamSpec
from raptor_description.urdf_gen import BASE_FRAME, TOOL_FRAME, urdf_from_config
from raptor_dynamics.model import RaptorModel

#: The nodes' parameter naming the keep-out file (`load_keep_out`; '' = the packaged one).
KEEP_OUT_FILE_SPEC = ParamSpec(
    'keep_out_file',
    '',
    'Keep-out volumes YAML; empty = raptor_description config/keep_out.yaml.',
    read_only=True,
)

#: Volume types and the dimension fields each one takes.
VOLUME_FIELDS: dict[str, tuple[str, ...]] = {
    'box': ('size',),
    'sphere': ('radius',),
    'cylinder': ('radius', 'length'),
    'half_space': (),
}
VOLUME_TYPES = tuple(VOLUME_FIELDS)
_ENTRY_FIELDS = {'name', 'type', 'frame', 'pose'} | {
    f for fs in VOLUME_FIELDS.values() for f in fs
}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Non-adjacent link pairs left out of the self-collision check. Link 4 (0.121 m) is
#: shorter than the 0.127 m section, so the boxes of link 3 and link 5 are 0.121 m apart
#: when straight and closer than the 0.05 m margin at ordinary wrist poses (the thesis
#: end pose: 0.045 m), which the real joint housings are not. Folding the wrist back onto
#: the forearm is still caught: link 6 and the tool against link 3, and link 6 against link 4.
EXEMPT_SELF_PAIRS = (('raptor_link3', 'raptor_link5'),)


class KeepOutError(ValueError):
    """A keep-out file is unreadable or an entry has a bad field."""


@dataclass(frozen=True)
class Volume:
    """One keep-out volume in raptor_base: pose (xyz [m], rpy [rad]) and dimensions [m]."""

    name: str
    type: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, float, float] | None = None
    radius: float | None = None
    length: float | None = None
    frame: str = BASE_FRAME

    def placement(self) -> pin.SE3:
        """Pose of the volume in raptor_base."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.array(self.xyz, dtype=float))

    def shape(self) -> coal.CollisionGeometry:
        """Return the coal shape in the volume's own frame (half_space: z <= 0 of that frame)."""
        if self.type == 'box':
            return coal.Box(*self.size)
        if self.type == 'sphere':
            return coal.Sphere(self.radius)
        if self.type == 'cylinder':
            return coal.Cylinder(self.radius, self.length)
        return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)


def default_keep_out_file() -> Path:
    """raptor_description's config/keep_out.yaml (source tree or install)."""
    return share_file('raptor_description', 'config', 'keep_out.yaml')


def _number(where: str, field: str, value: Any, positive: bool = False) -> float:
    key = f'{where}: {field}'
    if positive:
        return yaml_numbers.positive(value, key, KeepOutError, ' m')
    return yaml_numbers.number(value, key, KeepOutError)


def _triple(
    where: str, field: str, value: Any, positive: bool = False
) -> tuple[float, float, float]:
    yaml_numbers.numbers(value, f'{where}: {field}', 3, KeepOutError)
    return tuple(_number(where, f'{field}[{i}]', v, positive) for i, v in enumerate(value))


def parse_volume(index: int, entry: Any, reserved: Sequence[str] = ()) -> Volume:
    """Return the Volume of entry `keep_out[index]`; KeepOutError names the entry and the field."""
    where = f'keep_out[{index}]'
    if not isinstance(entry, dict):
        raise KeepOutError(
            f'{where}: expected a mapping with name, type, frame, pose, got {entry!r}'
        )
    name = entry.get('name')
    if not isinstance(name, str) or not name.strip():
        raise KeepOutError(f'{where}: name: expected a non-empty string, got {name!r}')
    where = f'keep_out[{index}] {name!r}'
    if name in reserved:
        raise KeepOutError(f'{where}: name: {name!r} is the name of an arm link')
    unknown = sorted(set(entry) - _ENTRY_FIELDS)
    if unknown:
        raise KeepOutError(
            f'{where}: {unknown[0]}: unknown field (known: {", ".join(sorted(_ENTRY_FIELDS))})'
        )
    kind = entry.get('type')
    if kind not in VOLUME_FIELDS:
        raise KeepOutError(f'{where}: type: {kind!r} is not one of {", ".join(VOLUME_TYPES)}')
    frame = entry.get('frame', BASE_FRAME)
    if frame != BASE_FRAME:
        raise KeepOutError(
            f'{where}: frame: {frame!r} is not supported (volumes are fixed to {BASE_FRAME})'
        )
    pose = entry.get('pose')
    if not isinstance(pose, dict):
        raise KeepOutError(
            f'{where}: pose: expected a mapping {{xyz: [x, y, z], rpy: [r, p, y]}}, got {pose!r}'
        )
    extra = sorted(set(pose) - {'xyz', 'rpy'})
    if extra:
        raise KeepOutError(f'{where}: pose.{extra[0]}: unknown field (known: xyz, rpy)')
    if 'xyz' not in pose:
        raise KeepOutError(f'{where}: pose.xyz: missing')
    xyz = _triple(where, 'pose.xyz', pose['xyz'])
    rpy = _triple(where, 'pose.rpy', pose.get('rpy', [0.0, 0.0, 0.0]))
    wanted = VOLUME_FIELDS[kind]
    for field in ('size', 'radius', 'length'):
        if field in entry and field not in wanted:
            raise KeepOutError(
                f'{where}: {field}: a {kind} has no {field}'
                + (f' (it takes {", ".join(wanted)})' if wanted else '')
            )
        if field in wanted and field not in entry:
            raise KeepOutError(f'{where}: {field}: missing (a {kind} needs {", ".join(wanted)})')
    return Volume(
        name=name,
        type=kind,
        xyz=xyz,
        rpy=rpy,
        frame=frame,
        size=_triple(where, 'size', entry['size'], positive=True) if 'size' in wanted else None,
        radius=_number(where, 'radius', entry['radius'], True) if 'radius' in wanted else None,
        length=_number(where, 'length', entry['length'], True) if 'length' in wanted else None,
    )


def parse_keep_out(data: Any, reserved: Sequence[str] = ()) -> tuple[Volume, ...]:
    """Return the volumes of a loaded keep-out document (a mapping with the list `keep_out`)."""
    if not isinstance(data, dict) or 'keep_out' not in data:
        raise KeepOutError(
            'expected a mapping with the top-level key keep_out (a list of volumes)'
        )
    unknown = sorted(set(data) - {'keep_out'})
    if unknown:
        raise KeepOutError(f'{unknown[0]}: unknown top-level key (known: keep_out)')
    entries = data['keep_out'] or []
    if not isinstance(entries, list):
        raise KeepOutError(f'keep_out: expected a list of volumes, got {type(entries).__name__}')
    volumes, seen = [], set()
    for i, entry in enumerate(entries):
        v = parse_volume(i, entry, reserved)
        if v.name in seen:
            raise KeepOutError(f'keep_out[{i}] {v.name!r}: name: used by an earlier entry')
        seen.add(v.name)
        volumes.append(v)
    return tuple(volumes)


def load_keep_out(
    path: str | Path | None = None, reserved: Sequence[str] = ()
) -> tuple[Volume, ...]:
    """Return the volumes of a keep-out YAML (default: `default_keep_out_file()`).

    KeepOutError (a ValueError) starts with the file name and names the entry and the field.
    """
    path = Path(path) if path else default_keep_out_file()
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise KeepOutError(f'{path}: cannot read: {exc.strerror or exc}') from exc
    except yaml.YAMLError as exc:
        raise KeepOutError(f'{path}: not valid YAML: {exc}') from exc
    try:
        return parse_keep_out(data, reserved)
    except KeepOutError as exc:
        raise KeepOutError(f'{path}: {exc}') from exc


@dataclass(slots=True)
class Proximity:
    """One pair: a link (a) and a volume or another link (b), in raptor_base.

    distance [m] (negative when they overlap); point_a, point_b: the witness points [m];
    normal: unit vector from a towards b (moving a along it closes the gap); points and
    normal are None for a closest pair beyond the query distance;
    joint_a, joint_b: the joints that carry them (0: fixed to the base).
    """

    name_a: str
    name_b: str
    distance: float
    point_a: np.ndarray | None
    point_b: np.ndarray | None
    normal: np.ndarray | None
    joint_a: int
    joint_b: int


@dataclass(slots=True)
class Query:
    """The result of `KeepOut.query`: the closest pair, every pair within the query distance."""

    closest: Proximity | None
    near: list[Proximity]
    pairs_read: int


class KeepOut:
    """The arm's links and the keep-out volumes as one GeometryModel, with distance queries."""

    def __init__(
        self,
        model: RaptorModel,
        volumes: Sequence[Volume] = (),
        self_collision: bool = True,
        exempt: Sequence[tuple[str, str]] = EXEMPT_SELF_PAIRS,
    ) -> None:
        self.model = model.model
        self.data = self.model.createData()
        self.volumes = tuple(volumes)
        cfg = model.cfg
        gm = pin.buildGeomFromUrdfString(
            self.model, urdf_from_config(cfg, jaw=False), pin.GeometryType.COLLISION
        )
        names = [
            g.name.rsplit('_', 1)[0] if g.name.endswith('_0') else g.name
            for g in gm.geometryObjects
        ]
        tool = self._tool_box(model)
        if tool is not None:
            gm.addGeometryObject(tool)
            names.append(TOOL_FRAME)
        n_links = len(names)
        clash = sorted({v.name for v in self.volumes} & set(names))
        if clash:
            raise KeepOutError(f'volume name {clash[0]!r} is the name of an arm link')
        for v in self.volumes:
            gm.addGeometryObject(pin.GeometryObject(v.name, 0, 0, v.placement(), v.shape()))
            names.append(v.name)
        joints = [g.parentJoint for g in gm.geometryObjects]
        pairs = [(i, k) for i in range(n_links) for k in range(n_links, len(names))]
        if self_collision:
            skip = {frozenset(p) for p in exempt}
            pairs += [
                (i, j)
                for i in range(n_links)
                for j in range(i + 1, n_links)
                if abs(joints[i] - joints[j]) >= 2 and frozenset((names[i], names[j])) not in skip
            ]
        pairs.sort()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        self._results = self.geometry_data.distanceResults
        self.names = tuple(names)
        self.link_names = tuple(names[:n_links])
        self.joints = tuple(joints)
        self.pairs = tuple(pairs)
        self.pair_names = tuple((names[i], names[j]) for i, j in pairs)
        self._self_pair = np.array([j < n_links for _, j in pairs])
        self.lever = self._lever(gm, n_links)
        self._pair_lever = np.where(self._self_pair, 2.0 * self.lever, self.lever)
        self._lever_list = self._pair_lever.tolist()
        # key_k = d_k + lever_k * path at pair k's last computation: its bound is
        # key_k - lever_k * path.
        self._key = np.full(len(pairs), -np.inf)
        self._path = 0.0  # joint path length (1-norm) of the queried configurations [rad]
        self._q_prev: list[float] | None = None

    def _lever(self, gm: pin.GeometryModel, n_links: int) -> float:
        """Return the largest distance [m] of a point of any link box from any joint axis.

        That is a Lipschitz constant. A point on joint k's body is at most (the joint-to-joint
        offsets from joint 1 to joint k) + (its own distance from joint k's origin) from any joint
        origin before it.
        """
        md = self.model
        offsets = [
            float(np.linalg.norm(md.jointPlacements[j].translation)) for j in range(md.njoints)
        ]
        lever = 0.0
        for g in list(gm.geometryObjects)[:n_links]:
            half = np.array(g.geometry.halfSide)
            corners = np.array(np.meshgrid(*[[-h, h] for h in half])).reshape(3, -1).T
            reach = float(
                np.linalg.norm(
                    corners @ g.placement.rotation.T + g.placement.translation, axis=1
                ).max()
            )
            lever = max(lever, sum(offsets[2 : g.parentJoint + 1]) + reach)
        return lever

    @staticmethod
    def _tool_box(model: RaptorModel) -> pin.GeometryObject | None:
        """Return the massless tool (link 6's box to the flange) as a box on joint 6, or None."""
        link = model.cfg.links[-1]
        if link.long_axis != 'z':
            return None
        end = link.com[2] + link.length / 2.0  # flange-side end of link 6's box, on the flange z
        if end >= 0.0:
            return None
        frame = model.model.frames[model.tool_id]
        b, c = model.cfg.box_cross_section
        placement = frame.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, end / 2.0]))
        return pin.GeometryObject(
            TOOL_FRAME, frame.parentJoint, model.tool_id, placement, coal.Box(b, c, -end)
        )

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distance [m] of every pair (in `pairs` order) at q [rad], each one computed."""
        pin.computeDistances(self.model, self.data, self.geometry_model, self.geometry_data, q)
        d = np.fromiter((r.min_distance for r in self._results), float, len(self.pairs))
        self._note(q)
        self._key[:] = d + self._pair_lever * self._path
        return d

    def distance_gradients(self, q: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (d [P] m, G [P, nv] m/rad): every pair's distance at q, its gradient.

        G[k] = d d_k / dq for the pairs closer than `within` [m] (`approach_rows`, negated: the
        closing speed is minus the distance's rate), zero rows for the others.
        """
        d = self.distances(q)
        near_k = np.flatnonzero(d < within)
        grad = np.zeros((len(d), self.model.nv))
        if len(near_k):
            near = [self._proximity(k, self._results[k], float(d[k])) for k in near_k.tolist()]
            grad[near_k] = -self.approach_rows(q, near)
        return d, grad

    def forget(self) -> None:
        """Drop every remembered distance: the next query computes every pair."""
        self._key[:] = -np.inf

    def _note(self, q: np.ndarray) -> None:
        """Add the joint motion since the last call to the path length (for the bounds)."""
        now = q.tolist()
        if self._q_prev is not None:
            self._path += sum(abs(a - b) for a, b in zip(now, self._q_prev))
        self._q_prev = now

    def query(self, q: np.ndarray, within: float) -> Query:
        """Return the closest pair at q [rad], and every pair closer than `within` [m].

        With witness points and normals. Exact for both: a pair is computed (coal) when its lower
        bound, its last computed distance minus `lever` times the joint path length [rad, 1-norm]
        since, is below `within` or below the closest distance found. The closest pair carries
        witness points and a normal only when it is within `within`. q is not validated (hot path):
        a finite float vector of the model's size.
        """
        n = len(self.pairs)
        if not n:
            return Query(None, [], 0)
        pin.updateGeometryPlacements(
            self.model, self.data, self.geometry_model, self.geometry_data, q
        )
        self._note(q)
        path = self._path
        # bound_k = d_k(last computed) - lever_k (path - path then) = key_k - lever_k path
        bound = (self._key - self._pair_lever * path).tolist()
        due = [k for k in range(n) if bound[k] < within]
        if not due:
            due = [min(range(n), key=bound.__getitem__)]
        gm, gd, key, lever = self.geometry_model, self.geometry_data, self._key, self._lever_list
        near, done, best, best_k, count = [], set(), math.inf, -1, 0
        while due:
            for k in due:
                d = pin.computeDistance(gm, gd, k).min_distance
                key[k] = d + lever[k] * path
                done.add(k)
                if d < within:
                    near.append(self._proximity(k, self._results[k], d))
                if d < best:
                    best, best_k = d, k
            count += len(due)
            # A pair not computed whose bound is below the closest found may be closer still.
            due = [k for k in range(n) if bound[k] < best and k not in done]
        if best < within:
            closest = next(p for p in near if p.distance == best)
        else:
            i, j = self.pairs[best_k]
            closest = Proximity(
                self.names[i],
                self.names[j],
                best,
                None,
                None,
                None,
                self.joints[i],
                self.joints[j],
            )
        return Query(closest, near, count)

    def _proximity(self, k: int, r, d: float) -> Proximity:
        i, j = self.pairs[k]
        # coal's normal: a unit vector from the first object towards the second, a view of the
        # result (copied: the next computation of the pair overwrites it); the points are copies.
        return Proximity(
            self.names[i],
            self.names[j],
            float(d),
            r.getNearestPoint1(),
            r.getNearestPoint2(),
            np.array(r.normal),
            self.joints[i],
            self.joints[j],
        )

    def approach_rows(self, q: np.ndarray, near: Sequence[Proximity]) -> np.ndarray:
        """Return A [len(near), nv].

        A[k] qd = closing speed [m/s] of pair k along its normal at q.

        For a link against a volume n^T J_a(p_a) qd; for two links n^T (J_a(p_a) - J_b(p_b)) qd,
        J(p) the linear velocity Jacobian of the witness point p (raptor_base). From the
        world-frame joint Jacobians (spatial velocities at the base origin): the velocity of
        a point p carried by joint j is sum_{i <= j} (v_i + w_i x p) qd_i (a serial chain).
        """
        nv = self.model.nv
        rows = np.zeros((len(near), nv))
        if not near:
            return rows
        pin.computeJointJacobians(self.model, self.data, q)
        J = self.data.J
        lin, ang = J[:3], J[3:]
        for k, p in enumerate(near):
            n = p.normal
            row = n @ lin + _cross(p.point_a, n) @ ang
            row[p.joint_a :] = 0.0
            if p.joint_b:
                other = n @ lin + _cross(p.point_b, n) @ ang
                other[p.joint_b :] = 0.0
                row -= other
            rows[k] = row
        return rows


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return a x b of two 3-vectors (np.cross costs some 10 us on such small arrays)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
