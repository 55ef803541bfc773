"""The constrained inverse-dynamics QP of the paper's Eq. 1, for one frame, with ProxSuite.

Variables (42): generalized accelerations ``qacc`` [18] (MuJoCo's convention), stacked world-frame foot
forces ``f`` [4 x 3] acting at the contact points, joint torques ``tau`` [12]. Solved in scaled units
``z = x / scale`` with ``scale = (10 x3, 30 x3, 80 x12, m g x12, tau_bar x12)`` (base translation,
base rotation, joint accelerations, forces, torques; ``tau_bar`` the mean effort limit), so that each
quadratic term has unit weight and the Hessian is diagonal:

    min  sum_i w_acc  (z_acc  - z_acc_target)^2
       + sum_i w_f    (z_f    - z_f_target)^2   + w_smooth (z_f   - z_f_prev)^2
       + sum_i w_tau  (z_tau  - z_tau_target)^2 + w_smooth (z_tau - z_tau_prev)^2
    s.t. M qacc + h - qfrc_passive = S^T tau + J_c^T f           (floating-base dynamics)
         -tau_max <= tau <= tau_max
         0 <= f_z <= 4 m g,  |f_x|, |f_y| <= mu f_z               (stance feet)
         f = 0                                                    (swing feet)

The problem is always feasible (the accelerations are free), so any status other than solved is a
solver-settings or input bug: :func:`solve_frame` raises :class:`LabelSolveError`. ProxSuite's default
primal-infeasibility tolerance flags feasible frames: ``eps_primal_inf`` is tightened to 1e-12.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import proxsuite

from omnimimic_jax.core import robot

NUM_VARS = 42
ACC_SCALE = np.concatenate([[10.0] * 3, [30.0] * 3, [80.0] * 12])  # m/s^2, rad/s^2, rad/s^2
COM_SCALE = 10.0  # m/s^2, centre-of-mass acceleration (forward seeds only)
FRICTION = 1.0  # mu
FZ_MAX_FACTOR = 4.0  # f_z,max = 4 m g
SMOOTH_FACTOR = 0.2  # smoothing weight relative to the force / torque weights
ACC = slice(0, 18)
FORCE = slice(18, 30)
TAU = slice(30, 42)

# Tolerances: valid labels need dynamics residual <= 1e-4 and violations <= 2e-4 (paper, DMA notes).
EPS_ABS = 1e-10
EPS_PRIMAL_INF = 1e-12
MAX_ITER = 10_000
DYNAMICS_TOL = 1e-4
VIOLATION_TOL = 2e-4


class LabelSolveError(RuntimeError):
    """A frame's QP did not solve: the message names clip, condition and frame."""


@dataclasses.dataclass(frozen=True)
class FrameProblem:
    """Everything one frame's QP needs, in MuJoCo coordinates and SI units."""

    mass: np.ndarray  # [18, 18] M(q)
    bias: np.ndarray  # [18] C(q, v) v + g(q)
    passive: np.ndarray  # [18] qfrc_passive (joint damping)
    contact_jac: np.ndarray  # [4, 3, 18] Jacobians of the contact points
    stance: np.ndarray  # [4] bool
    acc_target: np.ndarray  # [18]
    force_target: np.ndarray  # [4, 3]
    tau_target: np.ndarray  # [12]
    force_weight: float = 1.0  # w_f (and w_tau): 1 = the paper's 1 / (m g)^2, 1 / tau_bar^2
    com_jac: np.ndarray | None = None  # [3, 18] d(p_com)/dq, for the centre-of-mass term
    com_weight: float = 0.0  # w_com on ((J_com (qacc - qacc_target)) / COM_SCALE)^2
    force_prev: np.ndarray | None = None  # [4, 3] previous completed frame, for smoothing
    tau_prev: np.ndarray | None = None  # [12]


@dataclasses.dataclass(frozen=True)
class FrameSolution:
    qacc: np.ndarray  # [18]
    force: np.ndarray  # [4, 3] world frame, at the contact points
    tau: np.ndarray  # [12]
    status: str
    iterations: int
    solve_time_s: float
    z: np.ndarray  # [42] scaled primal
    y: np.ndarray  # equality duals
    lam: np.ndarray  # inequality duals (ProxSuite sign convention: > 0 upper active, < 0 lower)


@dataclasses.dataclass(frozen=True)
class QPData:
    """The scaled QP ``min 1/2 z^T H z + g^T z  s.t.  A z = b,  l <= C z <= u``."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray


def variable_scale(total_mass: float) -> np.ndarray:
    """Scale [42] of the variables (SI units per unit of z)."""
    mg = total_mass * robot.GRAVITY
    return np.concatenate([ACC_SCALE, np.full(12, mg), np.full(12, robot.mean_effort_limit())])


def build_qp(problem: FrameProblem, total_mass: float) -> QPData:
    """The scaled QP of one frame (see the module docstring)."""
    scale = variable_scale(total_mass)
    mg = total_mass * robot.GRAVITY
    target = (
        np.concatenate([problem.acc_target, problem.force_target.reshape(-1), problem.tau_target]) / scale
    )
    weight = np.concatenate([np.ones(18), np.full(24, problem.force_weight)])
    # Quadratic: sum_i w_i (z_i - t_i)^2 (+ smoothing) = 1/2 z^T H z + g^T z + const.
    h_diag = 2.0 * weight
    g = -2.0 * weight * target
    if problem.force_prev is not None:
        prev = np.concatenate([problem.force_prev.reshape(-1), problem.tau_prev]) / scale[18:]
        w_s = SMOOTH_FACTOR * problem.force_weight
        h_diag[18:] += 2.0 * w_s
        g[18:] += -2.0 * w_s * prev
    hessian = np.diag(h_diag)
    if problem.com_weight > 0.0:
        # w_com |B (z_acc - t_acc)|^2 with B = J_com diag(ACC_SCALE) / COM_SCALE.
        b_com = problem.com_jac * ACC_SCALE[None, :] / COM_SCALE
        hessian[ACC, ACC] += 2.0 * problem.com_weight * b_com.T @ b_com
        g[ACC] += -2.0 * problem.com_weight * b_com.T @ (b_com @ target[ACC])
    # Dynamics: M qacc - S^T tau - J^T f = passive - h, in scaled variables.
    jac = problem.contact_jac.reshape(12, robot.NV)
    a_dyn = np.zeros((robot.NV, NUM_VARS))
    a_dyn[:, ACC] = problem.mass * ACC_SCALE[None, :]
    a_dyn[:, FORCE] = -jac.T * mg
    a_dyn[6:, TAU] = -np.eye(12) * robot.mean_effort_limit()
    b_dyn = problem.passive - problem.bias
    rows_a, rows_b = [a_dyn], [b_dyn]
    rows_c, lower, upper = [], [], []
    # Torque limits.
    c_tau = np.zeros((12, NUM_VARS))
    c_tau[:, TAU] = np.eye(12)
    rows_c.append(c_tau)
    lim = robot.EFFORT_LIMIT / robot.mean_effort_limit()
    lower.append(-lim)
    upper.append(lim)
    for j in range(robot.NUM_FEET):
        fx, fy, fz = 18 + 3 * j, 19 + 3 * j, 20 + 3 * j
        if problem.stance[j]:
            c = np.zeros((5, NUM_VARS))
            c[0, fz] = 1.0  # 0 <= f_z <= 4 m g (scaled: 0 .. 4)
            c[1, [fx, fz]] = [1.0, -FRICTION]  # f_x - mu f_z <= 0
            c[2, [fx, fz]] = [-1.0, -FRICTION]  # -f_x - mu f_z <= 0
            c[3, [fy, fz]] = [1.0, -FRICTION]
            c[4, [fy, fz]] = [-1.0, -FRICTION]
            rows_c.append(c)
            lower.append([0.0, -np.inf, -np.inf, -np.inf, -np.inf])
            upper.append([FZ_MAX_FACTOR, 0.0, 0.0, 0.0, 0.0])
        else:
            e = np.zeros((3, NUM_VARS))
            e[[0, 1, 2], [fx, fy, fz]] = 1.0
            rows_a.append(e)
            rows_b.append(np.zeros(3))
    return QPData(
        H=hessian,
        g=g,
        A=np.vstack(rows_a),
        b=np.concatenate(rows_b),
        C=np.vstack(rows_c),
        l=np.concatenate(lower).astype(np.float64),
        u=np.concatenate(upper).astype(np.float64),
    )


def solve_qp(data: QPData, max_iter: int = MAX_ITER):
    """Solve with ProxSuite dense; returns ProxSuite's results object."""
    qp = proxsuite.proxqp.dense.QP(data.H.shape[0], data.A.shape[0], data.C.shape[0])
    qp.settings.eps_abs = EPS_ABS
    qp.settings.eps_rel = 0.0
    qp.settings.eps_primal_inf = EPS_PRIMAL_INF
    qp.settings.max_iter = max_iter
    qp.settings.compute_timings = True
    qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
    # The variables are already scaled to unit weights: Ruiz equilibration only costs time here
    # (0.65 -> 0.37 ms per frame, same residuals).
    qp.init(data.H, data.g, data.A, data.b, data.C, data.l, data.u, compute_preconditioner=False)
    qp.solve()
    return qp.results


def solve_frame(
    problem: FrameProblem, total_mass: float, where: str = "", max_iter: int = MAX_ITER
) -> FrameSolution:
    """Solve one frame; raise :class:`LabelSolveError` (naming ``where``) unless it is solved."""
    for name in ("mass", "bias", "passive", "contact_jac", "acc_target", "force_target", "tau_target"):
        if not np.all(np.isfinite(getattr(problem, name))):
            raise LabelSolveError(f"{where}: non-finite input '{name}'")
    data = build_qp(problem, total_mass)
    res = solve_qp(data, max_iter)
    status = res.info.status.name
    if res.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        raise LabelSolveError(
            f"{where}: ProxSuite returned {status} after {res.info.iter} iterations "
            f"(primal residual {res.info.pri_res:.2e}, dual residual {res.info.dua_res:.2e}); "
            "Eq. 1 is always feasible, so this is a settings or input problem"
        )
    x = res.x * variable_scale(total_mass)
    return FrameSolution(
        qacc=x[ACC],
        force=x[FORCE].reshape(4, 3),
        tau=x[TAU],
        status=status,
        iterations=int(res.info.iter),
        solve_time_s=float(res.info.solve_time) * 1e-6,
        z=res.x.copy(),
        y=res.y.copy(),
        lam=res.z.copy(),
    )


def kkt_residuals(data: QPData, z: np.ndarray, y: np.ndarray, lam: np.ndarray, tol: float = 1e-7):
    """KKT conditions of a QP solution, checked independently of the solver's own report.

    Returns max-abs residuals of stationarity ``H z + g + A^T y + C^T lam = 0``, primal feasibility
    (equalities and bounds) and complementarity (``lam_i > 0`` only where ``C_i z = u_i``,
    ``lam_i < 0`` only where ``C_i z = l_i``).
    """
    stationarity = data.H @ z + data.g + data.A.T @ y + data.C.T @ lam
    cz = data.C @ z
    upper_gap = np.where(np.isfinite(data.u), data.u - cz, np.inf)
    lower_gap = np.where(np.isfinite(data.l), cz - data.l, np.inf)
    bound_violation = np.maximum(0.0, -np.minimum(upper_gap, lower_gap))
    compl_upper = np.where(lam > tol, np.abs(np.where(np.isfinite(upper_gap), upper_gap, 1.0)), 0.0)
    compl_lower = np.where(lam < -tol, np.abs(np.where(np.isfinite(lower_gap), lower_gap, 1.0)), 0.0)
    return {
        "stationarity": float(np.abs(stationarity).max()),
        "equality": float(np.abs(data.A @ z - data.b).max()),
        "bounds": float(bound_violation.max(initial=0.0)),
        "complementarity": float(np.maximum(compl_upper, compl_lower).max(initial=0.0)),
    }


def dynamics_residual(problem: FrameProblem, qacc, force, tau) -> float:
    """2-norm (N, N m) of ``M qacc + h - passive - S^T tau - J^T f``."""
    gen = problem.contact_jac.reshape(12, robot.NV).T @ np.asarray(force).reshape(-1)
    gen[6:] += tau
    return float(np.linalg.norm(problem.mass @ qacc + problem.bias - problem.passive - gen))


def constraint_violation(stance: np.ndarray, force, tau, total_mass: float) -> float:
    """Largest violation (N, N m) of the torque, normal-force, friction and swing-force constraints."""
    force = np.asarray(force).reshape(4, 3)
    fz_max = FZ_MAX_FACTOR * total_mass * robot.GRAVITY
    v = [np.maximum(np.abs(tau) - robot.EFFORT_LIMIT, 0.0).max()]
    for j in range(robot.NUM_FEET):
        fx, fy, fz = force[j]
        if stance[j]:
            v += [max(-fz, 0.0), max(fz - fz_max, 0.0)]
            v += [max(abs(fx) - FRICTION * fz, 0.0), max(abs(fy) - FRICTION * fz, 0.0)]
        else:
            v.append(float(np.abs(force[j]).max()))
    return float(max(v))
