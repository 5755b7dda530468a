"""Identification of the arm's inertial and friction parameters from sampled runs (pure core).

Standard parameters pi (72): per link, Pinocchio's 10 [m, m cx, m cy, m cz, Ixx, Ixy, Iyy,
Ixz, Iyz, Izz] (inertia about the joint frame origin, `computeJointTorqueRegressor`
columns), then the viscous B_j and the Coulomb Fc_j of each joint:

    tau = Y(q, qd, qdd) pi_rb + diag(qd) B + diag(tanh(qd / v_c)) Fc

**Data equation per sample interval** (`interval_rows`). A command is held from the state it
answered (t_k) to the next one (t_k+1): the plant, the emulator and the RS-485 arm all apply a
zero-order hold. Written over that interval, the dynamics need no acceleration:

    tau_k = [D qd]_k^k+1 / h + mean over [t_k, t_k+1] of (G - dT/dq) + B (q_k+1 - q_k) / h
            + mean Fc tanh(qd/v_c)

D qd and G - dT/dq = G - (Ddot qd - C qd) are linear in pi (regressors of Pinocchio with and
without gravity, Ddot qd by a central difference along qd); the means are trapezoids. The
momentum and the viscous term are exact, whatever the joint's time constant: the wrist,
with D ~ 5e-3 kg m^2 against B = 50 N m s/rad, settles in 0.1 ms, so at 100 Hz an
acceleration would be noise and a midpoint velocity would be biased by B h / 2 (an apparent
inertia 50x the true one).

**Base parameters** (`base_parameters`): QR with column pivoting of the torque regressor
stacked over random states; the r independent columns are kept and the others are folded in,
beta = pi_independent + K pi_dependent (Gautier). r = 48 for this arm: 36 rigid-body
combinations and the 6 viscous and 6 Coulomb coefficients (`BaseParameters.names`).

**Fit** (`identify`): ordinary least squares, then weighted least squares with each joint's
rows divided by its residual standard deviation (Gautier & Poignet); the covariance of beta
gives the standard deviations. The **physically consistent** model (`consistent_fit`) is the
nearest one, in the metric of the weighted data, whose links have positive-definite
pseudo-inertias (mass > 0, inertia positive definite with the triangle inequalities) and whose
friction is >= 0: each link is parameterised by its log-Cholesky factor (Rucker & Wensing
2022), solved with scipy.optimize.least_squares, with a small pull towards the nominal model in
the directions the data cannot see.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np
import pinocchio as pin
import scipy.linalg
from scipy.optimize import least_squares

from raptor_description.config import N_JOINTS as N
from raptor_dynamics.model import COULOMB_VELOCITY, RaptorModel
from raptor_dynamics.overlay import JointFriction, LinkInertial, ModelOverlay

N_LINK = 10
N_RB = N * N_LINK
N_STD = N_RB + 2 * N
LINK_PARAM_NAMES = ('m', 'mcx', 'mcy', 'mcz', 'Ixx', 'Ixy', 'Iyy', 'Ixz', 'Iyz', 'Izz')
STANDARD_NAMES = tuple(
    [f'{p}{i + 1}' for i in range(N) for p in LINK_PARAM_NAMES]
    + [f'fv{j + 1}' for j in range(N)]
    + [f'fc{j + 1}' for j in range(N)]
)


class IdentificationError(ValueError):
    """The data cannot give a model: too few samples, not enough excitation, no torques."""


def standard_parameters(model: RaptorModel) -> np.ndarray:
    """Return pi (72) of a model: its 60 inertial parameters, viscous B, Coulomb Fc."""
    return np.concatenate(
        [model.dynamic_parameters(), model.viscous_friction, model.coulomb_friction]
    )


class Regressors:
    """Regressor evaluations for one arm geometry (kinematics and gravity of `model`)."""

    def __init__(self, model: RaptorModel) -> None:
        self.model = model.model.copy()
        self.data = self.model.createData()
        self.free = model.model.copy()
        self.free.gravity.linear = np.zeros(3)
        self.free_data = self.free.createData()
        self._zero = np.zeros(N)

    def torque(self, q, qd, qdd) -> np.ndarray:
        """(6, 72): tau = this @ pi at (q, qd, qdd)."""
        y = pin.computeJointTorqueRegressor(self.model, self.data, q, qd, qdd)
        return np.hstack([y, np.diag(qd), np.diag(np.tanh(qd / COULOMB_VELOCITY))])

    def momentum(self, q, qd) -> np.ndarray:
        """(6, 60): D(q) qd = this @ pi_rb."""
        return pin.computeJointTorqueRegressor(self.free, self.free_data, q, self._zero, qd).copy()

    def potential_force(self, q, qd) -> np.ndarray:
        """(6, 60): G(q) - dT/dq = this @ pi_rb, with dT/dq = Ddot qd - C(q, qd) qd."""
        g = pin.computeJointTorqueRegressor(
            self.model, self.data, q, self._zero, self._zero
        ).copy()
        c_qd = pin.computeJointTorqueRegressor(self.free, self.free_data, q, qd, self._zero).copy()
        speed = float(np.linalg.norm(qd))
        if speed == 0.0:
            return g
        s = 1e-5 / speed
        d_dot = (self.momentum(q + s * qd, qd) - self.momentum(q - s * qd, qd)) / (2.0 * s)
        return g - (d_dot - c_qd)

    def interval_rows(self, q, qd, t) -> np.ndarray:
        """Return the (n, 6, 72) rows of the interval equation (module doc).

        For states q, qd [n+1, 6] at times t [n+1]: rows[k] @ pi = the torque held over
        [t_k, t_k+1].
        """
        q, qd, t = np.asarray(q, float), np.asarray(qd, float), np.asarray(t, float)
        n = len(t) - 1
        p = np.array([self.momentum(q[k], qd[k]) for k in range(n + 1)])
        f = np.array([self.potential_force(q[k], qd[k]) for k in range(n + 1)])
        tc = np.tanh(qd / COULOMB_VELOCITY)
        h = np.diff(t)[:, None, None]
        rows = np.zeros((n, N, N_STD))
        rows[:, :, :N_RB] = (p[1:] - p[:-1]) / h + 0.5 * (f[1:] + f[:-1])
        eye = np.eye(N)
        rows[:, :, N_RB : N_RB + N] = eye * ((q[1:] - q[:-1]) / h[:, :, 0])[:, None, :]
        rows[:, :, N_RB + N :] = eye * (0.5 * (tc[1:] + tc[:-1]))[:, None, :]
        return rows


@dataclass(frozen=True)
class BaseParameters:
    """beta = E @ pi: the identifiable combinations of the standard parameters."""

    independent: np.ndarray  # [r] indices of pi kept as columns
    E: np.ndarray  # [r, 72]

    @property
    def count(self) -> int:
        return len(self.independent)

    def names(self, tol: float = 1e-9) -> list[str]:
        """Return each base parameter as its combination of standard parameters.

        E.g. 'Izz1 + Iyy2 + 0.44 m3'.
        """
        out = []
        for row in self.E:
            terms = []
            for j in np.nonzero(np.abs(row) > tol)[0]:
                c = row[j]
                coef = '' if abs(c - 1.0) < 1e-9 else ('-' if abs(c + 1.0) < 1e-9 else f'{c:.6g} ')
                terms.append(f'{coef}{STANDARD_NAMES[j]}')
            out.append(' + '.join(terms).replace('+ -', '- '))
        return out


def random_states(model: RaptorModel, n: int, seed: int = 0):
    """Return n random (q, qd, qdd) within the limits.

    q within the position limits, qd within +-limit, qdd in +-2 rad/s^2.
    """
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (
            rng.uniform(model.lower, model.upper),
            rng.uniform(-1.0, 1.0, N) * model.velocity_limit,
            rng.uniform(-2.0, 2.0, N),
        )


def base_parameters(
    model: RaptorModel, samples: int = 300, seed: int = 0, rtol: float = 1e-8
) -> BaseParameters:
    """Return the arm's base parameters (viscous and Coulomb friction included), by pivoted QR."""
    reg = Regressors(model)
    w = np.vstack([reg.torque(q, qd, qdd) for q, qd, qdd in random_states(model, samples, seed)])
    # Scale the columns so that the rank decision does not depend on units.
    scale = np.linalg.norm(w, axis=0)
    nz = scale > 1e-12 * scale.max()
    ws = np.where(nz, w / np.where(nz, scale, 1.0), 0.0)
    _, r_mat, perm = scipy.linalg.qr(ws, mode='economic', pivoting=True)
    diag = np.abs(np.diag(r_mat))
    rank = int(np.sum(diag > rtol * diag[0]))
    ind, dep = perm[:rank], perm[rank:]
    k_scaled = scipy.linalg.solve_triangular(r_mat[:rank, :rank], r_mat[:rank, rank:])
    # Back to unscaled parameters: w[:, dep] = w[:, ind] @ K with K = diag(1/s_ind) Ks diag(s_dep).
    s = np.where(nz, scale, 1.0)
    k = (k_scaled / s[ind][:, None]) * s[dep][None, :]
    k[:, ~nz[dep]] = 0.0
    k[np.abs(k) < 1e-10] = 0.0
    e = np.zeros((rank, N_STD))
    e[np.arange(rank), ind] = 1.0
    e[:, dep] = k
    order = np.argsort(ind)  # base parameters in the order of the standard ones
    return BaseParameters(ind[order], e[order])


@dataclass
class Fit:
    """A weighted least-squares fit of the base parameters."""

    base: BaseParameters
    beta: np.ndarray  # [r] WLS estimate
    std: np.ndarray  # [r] standard deviations
    joint_sigma: np.ndarray  # [6] residual standard deviation per joint (OLS) [N m], the weights
    condition: float  # of the weighted base regressor, columns scaled to unit norm
    chol: np.ndarray  # [r, r] upper factor of the weighted normal matrix (consistent fit)
    samples: int  # intervals used
    residual_rms: np.ndarray  # [6] of the WLS model on the fitted data [N m]
    extra: dict = field(default_factory=dict)

    @property
    def relative_std(self) -> np.ndarray:
        """Return std / |beta| (inf where beta is 0)."""
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(self.beta != 0.0, self.std / np.abs(self.beta), np.inf)


def scaled_condition(a: np.ndarray) -> float:
    """Condition number of `a` with its columns scaled to unit norm (independent of units)."""
    norms = np.linalg.norm(a, axis=0)
    if np.any(norms == 0.0):
        return float('inf')
    a = a / norms
    # Through the small normal matrix: an SVD of the tall matrix is far slower here, and the
    # eigenvalues resolve condition numbers up to ~1e7, well past what identification accepts.
    ev = np.linalg.eigvalsh(a.T @ a)
    return float(np.sqrt(ev[-1] / ev[0])) if ev[0] > 0.0 else float('inf')


def fit_base(
    rows: np.ndarray,
    tau: np.ndarray,
    base: BaseParameters,
    max_condition: float = 1e4,
    keep: np.ndarray | None = None,
) -> Fit:
    """Fit the base parameters by WLS on rows [n, 6, 72] and torques [n, 6].

    Only the equations where `keep` [n, 6] is true are used; IdentificationError when the data
    cannot determine them (fewer equations than 4 per parameter, or condition above
    max_condition).
    """
    n = rows.shape[0]
    r = base.count
    keep = np.ones((n, N), bool) if keep is None else np.asarray(keep, bool)
    if n * N < 4 * r:
        raise IdentificationError(
            f'too short a run: {n} samples give {n * N} equations for {r} base '
            f'parameters (at least {int(np.ceil(4 * r / N))} samples needed)'
        )
    if keep.sum() < 4 * r:
        cond = scaled_condition(rows[:, :, base.independent].reshape(n * N, r))
        raise IdentificationError(
            f'not enough excitation: the joints move in only {int(keep.sum())} of the '
            f'{n * N} equations (at least {4 * r} needed); the base regressor has condition '
            f'number {cond:.3g}: play an excitation trajectory (raptor_excitation)'
        )
    a = rows[:, :, base.independent] * keep[:, :, None]  # [n, 6, r], left-out equations zeroed
    tau = np.where(keep, tau, 0.0)
    a2 = a.reshape(n * N, r)
    y = tau.reshape(n * N)
    cond = scaled_condition(a2)
    if not np.isfinite(cond) or cond > max_condition:
        raise IdentificationError(
            f'not enough excitation: the base regressor has condition number {cond:.3g} '
            f'(columns scaled; at most {max_condition:g} accepted): play an excitation '
            'trajectory (raptor_excitation) that moves every joint'
        )
    beta_ols = np.linalg.lstsq(a2, y, rcond=None)[0]
    res = (y - a2 @ beta_ols).reshape(n, N)
    dof = np.maximum(keep.sum(axis=0) - r / N, 1.0)
    sigma = np.sqrt(np.sum(res**2, axis=0) / dof)
    sigma = np.maximum(sigma, 1e-9 * max(float(np.max(np.abs(tau))), 1.0))
    aw = (a / sigma[None, :, None]).reshape(n * N, r)
    yw = (tau / sigma[None, :]).reshape(n * N)
    beta = np.linalg.lstsq(aw, yw, rcond=None)[0]
    r_mat = np.linalg.qr(
        aw, mode='r'
    )  # aw^T aw = R^T R: the covariance and the consistent fit's metric
    res_w = yw - aw @ beta
    s2 = float(res_w @ res_w) / max(int(keep.sum()) - r, 1)
    r_inv = scipy.linalg.solve_triangular(r_mat, np.eye(r))
    std = np.sqrt(s2 * np.sum(r_inv**2, axis=1))
    residual = (y - a2 @ beta).reshape(n, N)
    return Fit(
        base,
        beta,
        std,
        sigma,
        scaled_condition(aw),
        r_mat,
        n,
        np.sqrt(np.sum(residual**2, axis=0) / np.maximum(keep.sum(axis=0), 1)),
    )


# ---- physical consistency: log-Cholesky parameterisation of each link's pseudo-inertia ----


def pseudo_inertia(p10: np.ndarray) -> np.ndarray:
    """Return the 4x4 pseudo-inertia J = [[Sigma, h], [h^T, m]] of Pinocchio's 10 parameters.

    About the frame origin.
    """
    m, h = p10[0], p10[1:4]
    xx, xy, yy, xz, yz, zz = p10[4:]
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    j = np.zeros((4, 4))
    j[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j[:3, 3] = j[3, :3] = h
    j[3, 3] = m
    return j


def from_pseudo_inertia(j: np.ndarray) -> np.ndarray:
    """Pinocchio's 10 parameters of a pseudo-inertia."""
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array(
        [
            j[3, 3],
            *j[:3, 3],
            inertia[0, 0],
            inertia[0, 1],
            inertia[1, 1],
            inertia[0, 2],
            inertia[1, 2],
            inertia[2, 2],
        ]
    )


def log_cholesky_to_params(theta: np.ndarray) -> np.ndarray:
    """10 parameters of J = U U^T, U upper triangular with positive diagonal from theta (10)."""
    alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3 = theta
    u = np.exp(alpha) * np.array(
        [
            [np.exp(d1), s12, s13, t1],
            [0.0, np.exp(d2), s23, t2],
            [0.0, 0.0, np.exp(d3), t3],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return from_pseudo_inertia(u @ u.T)


def params_to_log_cholesky(p10: np.ndarray) -> np.ndarray:
    """Invert `log_cholesky_to_params` for a physically consistent link (J positive definite)."""
    j = pseudo_inertia(p10)
    rev = np.eye(4)[::-1]
    lower = np.linalg.cholesky(rev @ j @ rev)
    u = rev @ lower @ rev  # upper triangular, J = U U^T
    a = u[3, 3]
    un = u / a
    return np.array(
        [
            np.log(a),
            np.log(un[0, 0]),
            np.log(un[1, 1]),
            np.log(un[2, 2]),
            un[0, 1],
            un[1, 2],
            un[0, 2],
            un[0, 3],
            un[1, 3],
            un[2, 3],
        ]
    )


def is_physically_consistent(pi: np.ndarray, tol: float = 0.0) -> bool:
    """Every link's pseudo-inertia positive definite and every friction coefficient >= 0."""
    for i in range(N):
        if np.linalg.eigvalsh(pseudo_inertia(pi[N_LINK * i : N_LINK * (i + 1)])).min() <= tol:
            return False
    return bool(np.all(pi[N_RB:] >= 0.0))


def _link_scales(prior: np.ndarray) -> np.ndarray:
    """Typical size of each standard parameter (mass, m l, m l^2 of each link; friction >= 1)."""
    out = []
    for i in range(N):
        p = prior[N_LINK * i : N_LINK * (i + 1)]
        m = max(p[0], 1e-3)
        length = max(np.sqrt(np.max(np.abs(p[4:])) / m), 0.05)
        out.append(np.array([m, *(3 * [m * length]), *(6 * [m * length**2])]))
    return np.concatenate([*out, np.maximum(np.abs(prior[N_RB:]), 1.0)])


def project_consistent(pi: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Return pi projected onto physically consistent links and friction >= 0.

    Each link's pseudo-inertia eigenvalues are raised to at least eps x its largest.
    """
    out = pi.copy()
    for i in range(N):
        sl = slice(N_LINK * i, N_LINK * (i + 1))
        w, v = np.linalg.eigh(pseudo_inertia(pi[sl]))
        floor = eps * max(abs(w).max(), 1e-12)
        out[sl] = from_pseudo_inertia((v * np.maximum(w, floor)) @ v.T)
    out[N_RB:] = np.maximum(out[N_RB:], 0.0)
    return out


def consistent_fit(
    fit: Fit, prior: np.ndarray, prior_weight: float = 1e-4
) -> tuple[np.ndarray, dict]:
    """Return the consistent standard parameters pi (72) nearest to the WLS fit, and a summary.

    Nearest in the metric of the weighted data, ||R (E pi - beta)||, plus a pull towards `prior`
    (the nominal model, consistent) that fixes what the data do not see: its curvature is
    prior_weight times the weakest direction the data do see, so it moves identified combinations
    by ~prior_weight of their uncertainty at most. First the linear least-squares solution of that
    cost; when some link is not physically consistent, the constrained fit over log-Cholesky
    factors from its projection.
    """
    e, r_mat, beta = fit.base.E, fit.chol, fit.beta
    scale = _link_scales(prior)
    re = (r_mat @ e) * scale  # in scaled parameters u = pi / scale
    sv = np.linalg.svd(re, compute_uv=False)
    w_prior = np.sqrt(prior_weight) * sv[fit.base.count - 1]
    a = np.vstack([re, w_prior * np.eye(N_STD)])
    rhs = np.concatenate([r_mat @ beta, w_prior * prior / scale])
    u = np.linalg.lstsq(a, rhs, rcond=None)[0]
    pi = u * scale
    method = 'linear least squares (consistent as it is)'
    nfev = 0
    if not is_physically_consistent(pi):
        method = 'constrained fit (log-Cholesky, scipy least_squares)'
        start = project_consistent(pi)

        def unpack(x: np.ndarray) -> np.ndarray:
            rb = np.concatenate(
                [log_cholesky_to_params(x[N_LINK * i : N_LINK * (i + 1)]) for i in range(N)]
            )
            return np.concatenate([rb, x[N_RB:]])

        def residuals(x: np.ndarray) -> np.ndarray:
            return a @ (unpack(x) / scale) - rhs

        def jacobian(x: np.ndarray) -> np.ndarray:
            d = np.eye(N_STD)
            for i in range(N):  # block-diagonal d pi / d x, by central differences per link
                sl = slice(N_LINK * i, N_LINK * (i + 1))
                for k in range(N_LINK):
                    xp, xm = x[sl].copy(), x[sl].copy()
                    xp[k] += 1e-6
                    xm[k] -= 1e-6
                    d[sl, N_LINK * i + k] = (
                        log_cholesky_to_params(xp) - log_cholesky_to_params(xm)
                    ) / 2e-6
            return a @ (d / scale[:, None])

        x0 = np.concatenate(
            [
                *(params_to_log_cholesky(start[N_LINK * i : N_LINK * (i + 1)]) for i in range(N)),
                start[N_RB:],
            ]
        )
        lower = np.concatenate([np.full(N_RB, -np.inf), np.zeros(2 * N)])
        sol = least_squares(
            residuals,
            x0,
            jac=jacobian,
            bounds=(lower, np.full(N_STD, np.inf)),
            method='trf',
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-10,
            max_nfev=200,
        )
        pi, nfev = unpack(sol.x), int(sol.nfev)
    info = {
        'method': method,
        'nfev': nfev,
        'data_misfit': float(
            np.linalg.norm(r_mat @ (e @ pi - beta))
        ),  # weighted residual std units
        'base_change_in_std': float(np.max(np.abs(e @ pi - beta) / np.maximum(fit.std, 1e-300))),
    }
    return pi, info


def overlay_from_parameters(model: RaptorModel, pi: np.ndarray) -> ModelOverlay:
    """Return the overlay (URDF conventions) of consistent standard parameters pi.

    For the links and joints of `model`.
    """
    links = {}
    for i, link in enumerate(model.cfg.links):
        inertia = pin.Inertia.FromDynamicParameters(
            np.asarray(pi[N_LINK * i : N_LINK * (i + 1)], float)
        )
        links[link.name] = LinkInertial.from_pinocchio(inertia)
    joints = {
        name: JointFriction(float(pi[N_RB + j]), float(pi[N_RB + N + j]))
        for j, name in enumerate(model.cfg.joints.names)
    }
    return ModelOverlay(links, joints)


@dataclass
class Identification:
    """Everything `identify` found: the fit, the consistent model, the validation, the timings."""

    fit: Fit
    pi: np.ndarray  # [72] physically consistent standard parameters
    prior: np.ndarray  # [72] of the prior (nominal) model
    consistent: dict  # consistent_fit's summary
    overlay: ModelOverlay
    validation: dict | None  # t, measured, predicted, nominal, rms, relative_rms, nominal_rms
    training: dict  # rms, relative_rms of the consistent model on the fitted data
    timings: dict

    def summary_lines(self, joint_names) -> list[str]:
        f = self.fit
        lines = [
            f'{f.samples} samples, {f.base.count} base parameters, scaled condition number '
            f'{f.condition:.1f}',
            f'{"base parameter":<58} {"value":>12} {"std":>10} {"std %":>7}',
        ]
        for name, b, s in zip(f.base.names(), f.beta, f.std):
            rel = 100.0 * s / abs(b) if b != 0.0 else float('inf')
            lines.append(f'{name[:58]:<58} {b:12.5g} {s:10.3g} {rel:7.2f}')
        lines.append(
            f'physically consistent fit: misfit {self.consistent["data_misfit"]:.3g} (weighted), '
            f'largest base change {self.consistent["base_change_in_std"]:.2f} std'
        )
        lines.append(
            f'{"joint":<16} {"viscous":>10} {"coulomb":>10} {"train RMS":>10} {"valid RMS":>10} '
            f'{"valid %":>8} {"nominal %":>9}'
        )
        for j, name in enumerate(joint_names):
            v = self.validation
            vr = (
                f'{v["rms"][j]:10.3g} {100 * v["relative_rms"][j]:8.2f} '
                f'{100 * v["nominal_relative_rms"][j]:9.2f}'
                if v is not None
                else f'{"-":>10} {"-":>8} {"-":>9}'
            )
            lines.append(
                f'{name:<16} {self.pi[N_RB + j]:10.4g} {self.pi[N_RB + N + j]:10.4g} '
                f'{self.training["rms"][j]:10.3g} {vr}'
            )
        if self.validation is not None:
            lines.append(
                f'validation torque RMS error {100 * self.validation["overall_relative_rms"]:.2f} '
                f'% (nominal model {100 * self.validation["nominal_overall_relative_rms"]:.2f} %)'
            )
        lines.append('time: ' + ', '.join(f'{k} {v:.2f} s' for k, v in self.timings.items()))
        return lines

    def overlay_with_report(self, source: str = '') -> ModelOverlay:
        """Return the overlay plus its base parameters (value, std) and the fit's summary."""
        f = self.fit
        extra = {
            'base_parameters': [
                {'name': n, 'value': float(b), 'std': float(s)}
                for n, b, s in zip(f.base.names(), f.beta, f.std)
            ],
            'identification': {
                'source': str(source),
                'samples': int(f.samples),
                'condition_number': float(f.condition),
                'training_rms_Nm': [float(v) for v in self.training['rms']],
                **(
                    {
                        'validation_rms_Nm': [float(v) for v in self.validation['rms']],
                        'validation_relative_rms': [
                            float(v) for v in self.validation['relative_rms']
                        ],
                    }
                    if self.validation is not None
                    else {}
                ),
            },
        }
        return ModelOverlay(self.overlay.links, self.overlay.joints, extra)


def _rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(x**2, axis=0))


#: [rad/s] a joint's equation of an interval is fitted only when the joint moves at least this
#: fast, one way, over the whole interval: slower, the smoothed Coulomb law is stiff (Fc / v_c
#: of damping: joint 1 sticks with a 30 ms time constant) and the trapezoid does not follow it.
MIN_SPEED = 5 * COULOMB_VELOCITY


def moving_rows(qd: np.ndarray, min_speed: float = MIN_SPEED) -> np.ndarray:
    """[S-1, 6]: joint j moves faster than min_speed, without reversing, over interval k."""
    a, b = qd[:-1], qd[1:]
    return (np.abs(a) > min_speed) & (np.abs(b) > min_speed) & (np.sign(a) == np.sign(b))


def identify(
    prior_model: RaptorModel,
    t,
    q,
    qd,
    tau,
    usable=None,
    validation: float = 0.25,
    max_condition: float = 1e3,
    prior_weight: float = 1e-4,
    min_speed: float = MIN_SPEED,
) -> Identification:
    """Identify from states (t [S], q, qd [S, 6]) and the torque held over each interval.

    The torque is tau [S-1, 6]; `usable` [S-1] marks the intervals with a known torque. The last
    `validation` fraction of the intervals (by time) is held out. A joint's equations where it
    moves slower than `min_speed` are not fitted (`MIN_SPEED`). The prior model gives the geometry
    and the prior of the consistent fit.
    """
    timings = {}
    started = time.monotonic()
    t, q, qd, tau = (np.asarray(x, float) for x in (t, q, qd, tau))
    n = len(t) - 1
    usable = np.ones(n, bool) if usable is None else np.asarray(usable, bool)
    if n < 2 or tau.shape != (n, N):
        raise IdentificationError(f'too short a run: {len(t)} states')
    split = (
        n
        if validation <= 0.0
        else int(np.searchsorted(t[:-1], t[0] + (1.0 - validation) * (t[-1] - t[0])))
    )
    reg = Regressors(prior_model)
    rows = reg.interval_rows(q, qd, t)
    timings['regressor_s'] = time.monotonic() - started
    train = usable.copy()
    train[split:] = False
    base = base_parameters(prior_model)
    t0 = time.monotonic()
    keep = moving_rows(qd, min_speed)[train]
    fit = fit_base(rows[train], tau[train], base, max_condition=max_condition, keep=keep)
    timings['least_squares_s'] = time.monotonic() - t0
    prior = standard_parameters(prior_model)
    t0 = time.monotonic()
    pi, info = consistent_fit(fit, prior, prior_weight)
    timings['consistent_fit_s'] = time.monotonic() - t0
    pred = rows @ pi
    res_train = pred[train] - tau[train]
    training = {
        'rms': _rms(res_train),
        'relative_rms': _rms(res_train) / np.maximum(_rms(tau[train]), 1e-12),
    }
    val = None
    valid = usable.copy()
    valid[:split] = False
    if valid.sum() >= 2:
        measured, nominal = tau[valid], rows[valid] @ prior
        r, rn = pred[valid] - measured, nominal - measured
        scale = np.maximum(_rms(measured), 1e-12)
        val = {
            't': t[:-1][valid],
            'measured': measured,
            'predicted': pred[valid],
            'nominal': nominal,
            'rms': _rms(r),
            'relative_rms': _rms(r) / scale,
            'nominal_rms': _rms(rn),
            'nominal_relative_rms': _rms(rn) / scale,
            'overall_relative_rms': float(np.sqrt(np.sum(r**2) / np.sum(measured**2))),
            'nominal_overall_relative_rms': float(np.sqrt(np.sum(rn**2) / np.sum(measured**2))),
        }
    timings['identify_s'] = time.monotonic() - started
    return Identification(
        fit, pi, prior, info, overlay_from_parameters(prior_model, pi), val, training, timings
    )


#: [N m] Coulomb friction of the perturbed ("true") test arms before their random factor.
TEST_COULOMB = (20.0, 30.0, 15.0, 5.0, 2.0, 2.0)


def perturbed_overlay(
    nominal: RaptorModel,
    seed: int,
    mass_change: float = 0.3,
    viscous_change: float = 0.3,
    coulomb=TEST_COULOMB,
    coulomb_change: float = 0.5,
) -> ModelOverlay:
    """Return a hidden "true" arm for tests and benchmarks.

    Each link's mass (and, same box, its inertia) times a factor drawn in 1 +- mass_change, each
    viscous coefficient times 1 +- viscous_change, Coulomb friction `coulomb` times 1 +-
    coulomb_change, all uniform from `seed`.
    """
    rng = np.random.default_rng(seed)
    links = {}
    for i, link in enumerate(nominal.cfg.links):
        li = LinkInertial.from_pinocchio(nominal.model.inertias[i + 1])
        f = 1.0 + rng.uniform(-mass_change, mass_change)
        links[link.name] = LinkInertial(li.mass * f, li.com, tuple(v * f for v in li.inertia))
    joints = {}
    for j, name in enumerate(nominal.joint_names):
        joints[name] = JointFriction(
            float(
                nominal.viscous_friction[j] * (1.0 + rng.uniform(-viscous_change, viscous_change))
            ),
            float(coulomb[j] * (1.0 + rng.uniform(-coulomb_change, coulomb_change))),
        )
    return ModelOverlay(links, joints)


def torque_shares(
    rows: np.ndarray, tau: np.ndarray, base: BaseParameters, beta: np.ndarray
) -> np.ndarray:
    """Return how much of some joint's torque each base parameter carries in these data.

    Per base parameter, the largest over joints of RMS(its column x its value) / RMS(joint
    torque).
    """
    a = rows[:, :, base.independent]
    rms_tau = np.maximum(np.sqrt(np.mean(tau**2, axis=0)), 1e-12)
    return np.max(np.sqrt(np.mean((a * beta) ** 2, axis=0)) / rms_tau[:, None], axis=0)
