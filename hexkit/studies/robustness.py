r"""INDI robustness margin: when does the discrete incremental loop converge with a nominal G_n?

Per eigenvalue lambda of P = G G_n^-1 (G the true effectiveness, G_n the controller's):

- the inner force recursion (Eqs. 19-23 made discrete) multiplies the acceleration error by
  1 - lambda each sample in the "true" scheme (ideal acceleration sensor, F_0 = F_{k-1}: stable
  for lambda in (0, 2)), and follows z^2 = (1 - lambda)(z + 1) / 2 in the "sync" scheme (the
  SRS's second-difference acceleration and synchronised F_0: stable for lambda in (0, 3))
  (:func:`inner_radius`);
- with the outer PD loop of Eq. 17 closed around it, frozen at a pose, the loop is a 3-state
  ("true") or 4-state ("sync") linear system whose spectral radius is the ``loop_*`` margin
  (:func:`loop_radius`, :func:`stable_lambda_interval`); this is the one sampled-loop model of
  hexkit (:func:`hexkit.studies.sensitivity.sampled_loop_radius` is its dimensionless form;
  :mod:`hexkit.studies.sync_margin` extends it with actuators and filters);
- with G_n^-1 = k X + Y (k the platform mass scale) the stable k at a pose follow in closed form
  from a symmetric-definite generalised eigenproblem (:func:`margin_map`'s ``k_bounds``).

The derivation, with the equations, is in docs/robustness.md.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from ..control.nominal import STATIC_NOMINALS, NominalG
from ..control.protocol import LoopGains
from ..errors import ParameterError, SingularPoseError, UnknownOptionError
from ..model.batch import BatchKinematics, batch_kinematics, cartesian_mass_batch, effectiveness_batch
from ..model.loader import HexapodModel
from ..model.newton_euler import MassProperties
from .workspace import Workspace, reachable_mass_batch

__all__ = [
    "MarginMap",
    "NOMINALS",
    "Nominal",
    "SCHEMES",
    "inner_radius",
    "loop_radius",
    "margin_map",
    "stable_lambda_interval",
]

SCHEMES = ("true", "sync")
# The G_n specification is hexkit.control.nominal's (one place); a static map at a pose sees "state" as
# "setpoint" (NominalG.static_source), so its names are the static ones.
NOMINALS = STATIC_NOMINALS
Nominal = NominalG  # the name this module's API has always used


# --- per-eigenvalue margins -------------------------------------------------------------------

def _check_scheme(scheme: str) -> None:
    if scheme not in SCHEMES:
        raise UnknownOptionError("INDI scheme", scheme, SCHEMES)


def inner_radius(lam: np.ndarray, scheme: str) -> np.ndarray:
    """Spectral radius of the inner (force) recursion per eigenvalue lambda of G G_n^-1 (any
    shape): |1 - lambda| ("true"), or the largest root modulus of z^2 = mu (z + 1) / 2 ("sync")."""
    _check_scheme(scheme)
    mu = 1.0 - np.asarray(lam, dtype=float)
    if scheme == "true":
        return np.abs(mu)
    disc = np.sqrt((mu * mu / 16 + mu / 2).astype(complex))
    return np.maximum(np.abs(mu / 4 + disc), np.abs(mu / 4 - disc))


def _loop_matrices(lam: np.ndarray, scheme: str, gains: LoopGains, dt: float) -> np.ndarray:
    lam = np.asarray(lam, dtype=float).ravel()
    kp, kd = gains.kp, gains.kd
    n = 3 if scheme == "true" else 4
    urow = np.zeros((lam.size, n))
    urow[:, 0], urow[:, 1] = -lam * kp, -lam * kd
    if scheme == "true":  # state (e_k, e_dot_k, u_{k-1})
        urow[:, 2] = 1 - lam
    else:  # state (e_k, e_dot_k, u_{k-1}, u_{k-2})
        urow[:, 2] = (1 - lam) / 2 + lam * kd * dt / 4
        urow[:, 3] = (1 - lam) / 2 - lam * kd * dt / 4
    A = np.zeros((lam.size, n, n))
    A[:, 0, 0], A[:, 0, 1], A[:, 1, 1] = 1.0, dt, 1.0
    A[:, 0] += 0.5 * dt * dt * urow
    A[:, 1] += dt * urow
    A[:, 2] = urow
    if scheme == "sync":
        A[:, 3, 2] = 1.0
    return A


def loop_radius(lam: np.ndarray, scheme: str, gains: LoopGains = LoopGains(), dt: float = 1e-3) -> np.ndarray:
    """Spectral radius of the frozen-pose closed loop (outer PD loop of Eq. 17, sampling ``dt``
    [s], inner recursion of ``scheme``) per eigenvalue lambda of G G_n^-1 (docs/robustness.md);
    same shape as ``lam``."""
    _check_scheme(scheme)
    lam = np.asarray(lam, dtype=float)
    ev = np.linalg.eigvals(_loop_matrices(lam, scheme, gains, dt))
    return np.abs(ev).max(axis=1).reshape(lam.shape)


@functools.lru_cache(maxsize=64)
def stable_lambda_interval(scheme: str, gains: LoopGains | None = None, dt: float = 1e-3,
                           tol: float = 1e-10) -> tuple[float, float]:
    """Open interval of eigenvalues lambda of G G_n^-1 for which the loop converges.

    Without ``gains``: the inner recursion alone, exactly (0, 2) ("true") or (0, 3) ("sync").
    With ``gains``: the frozen-pose loop with the outer PD loop, by a scan from lambda = 1 and
    bisection to ``tol``.
    """
    _check_scheme(scheme)
    if gains is None:
        return (0.0, 2.0) if scheme == "true" else (0.0, 3.0)

    def stable(x):
        return loop_radius(np.atleast_1d(x), scheme, gains, dt) < 1.0

    if not stable(1.0)[0]:
        raise ParameterError("gains", f"the outer loop is unstable even with an exact G_n ({gains}, dt {dt} s)")
    ends = []
    for grid in (1.0 / np.geomspace(1.0, 1e6, 600), np.linspace(1.0, 10.0, 901)):
        ok = stable(grid)
        first_bad = np.flatnonzero(~ok)
        if first_bad.size == 0:
            ends.append(float(grid[-1]) if grid[-1] < 1 else math.inf)
            continue
        good, bad = float(grid[first_bad[0] - 1]), float(grid[first_bad[0]])
        while abs(bad - good) > tol:
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if stable(mid)[0] else (good, mid)
        ends.append(good)
    return ends[0], ends[1]


@functools.lru_cache(maxsize=64)
def _loop_unimodal_from(scheme: str, gains: LoopGains, dt: float) -> float:
    # The smallest lambda from which the loop radius decreases and then increases (checked on
    # a fine grid up to lambda = 10; math.inf if it does not). Over such a range its maximum
    # over a pose's six eigenvalues is at the smallest or the largest one, which saves
    # evaluating the other four. (Near lambda = 0 the radius rises from 1 first.)
    lam = np.concatenate([np.geomspace(1e-5, 1.0, 3000, endpoint=False), np.linspace(1.0, 10.0, 4000)])
    d = np.diff(loop_radius(lam, scheme, gains, dt))
    turn = int(np.argmin(np.cumsum(d)))  # global minimum of the radius on the grid
    if np.any(d[turn + 1:] < -1e-15):
        return math.inf
    rising = np.flatnonzero(d[:turn] > 1e-15)
    return float(lam[rising[-1] + 1]) if rising.size else float(lam[0])


# --- maps over the workspace ------------------------------------------------------------------

def _nominal_parts(hexapod: HexapodModel, kin: BatchKinematics, mp: MassProperties,
                   nominal: Nominal) -> tuple[np.ndarray, np.ndarray | None]:
    # G_n(k)^-1 = k X + Y, X = H^-1 M_p H^-T, Y = H^-1 M_legs H^-T (at the nominal's pose).
    if nominal.static_source == "neutral":
        kin = batch_kinematics(hexapod, np.zeros((1, 6)))
    Mp, Ml = cartesian_mass_batch(kin, mp)
    Hinv = np.linalg.inv(kin.H)
    HinvT = Hinv.transpose(0, 2, 1)
    X = Hinv @ Mp @ HinvT
    Y = Hinv @ Ml @ HinvT if nominal.model == "full" else None
    return X, Y


def _sym(A):
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def _crossings(C, X, Y):
    # The six k at which an eigenvalue of G (k X + Y) crosses a level c, ascending, (N, 6): the
    # eigenvalues of the symmetric-definite pencil (C^T X C, c I - C^T Y C), G = C C^T.
    # eig(A^-1 B) = eig(D^-1 B D^-T) with A = C^T X C = D D^T and B = c I - C^T Y C.
    Ct = np.swapaxes(C, -1, -2)
    Dinv = np.linalg.inv(np.linalg.cholesky(_sym(Ct @ X @ C)))
    DinvT = np.swapaxes(Dinv, -1, -2)
    P1 = _sym(Dinv @ DinvT)
    if Y is None:
        base = np.linalg.eigvalsh(P1)
        return lambda c: c * base if c >= 0 else c * base[:, ::-1]
    P2 = _sym(Dinv @ Ct @ Y @ C @ DinvT)
    return lambda c: np.linalg.eigvalsh(c * P1 - P2)


def _k_interval(C, X, Y, interval):
    lo, hi = interval
    roots = _crossings(C, X, Y)
    n = len(C)
    k_lo = np.maximum(roots(lo)[:, -1], 0.0) if (lo > 0 or Y is not None) else np.zeros(n)
    k_hi = roots(hi)[:, 0] if math.isfinite(hi) else np.full(n, np.inf)
    empty = k_hi <= k_lo
    return np.where(empty, np.nan, k_lo), np.where(empty, np.nan, k_hi)


class MarginMap(NamedTuple):
    """INDI margins over a workspace; one row per pose, NaN where unreachable.

    Attributes:
        nominal: The controller's G_n.
        eigenvalues: lambda of G G_n^-1, ascending, shape (N, 6) (all 1 when G_n = G).
        rho: scheme -> inner-loop spectral radius, shape (N,): "true" is rho(I - G G_n^-1).
        rho_loop: scheme -> frozen-pose closed-loop spectral radius with the outer loop, (N,).
        k_bounds: "<scheme>" (inner loop) or "loop_<scheme>" -> (k_lower, k_upper), each (N,):
            the open interval of platform-mass scales k for which that margin is below 1 at
            the pose (k_lower = 0: any lighter model converges; NaN: no stable k).
        lambda_intervals: the same keys -> the stable interval of lambda used.
    """

    nominal: Nominal
    eigenvalues: np.ndarray
    rho: dict
    rho_loop: dict
    k_bounds: dict
    lambda_intervals: dict


def margin_map(hexapod: HexapodModel, workspace: Workspace, nominal: NominalG = NominalG("setpoint", "platform"),
               gains: LoopGains = LoopGains(), dt: float = 1e-3, mp: MassProperties | None = None) -> MarginMap:
    """The INDI margins (docs/robustness.md) at every reachable pose of ``workspace``, for the
    true plant G (platform and legs, :func:`hexkit.studies.workspace.cartesian_mass_batch`) and the
    nominal G_n with its mass scale.

    Raises:
        WorkspaceError: no pose of the set is reachable. SingularPoseError: G is singular.
    """
    ok, kin, mp, Mp, Ml = reachable_mass_batch(hexapod, workspace, mp)
    G = effectiveness_batch(kin, Mp + Ml)
    try:
        C = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        raise SingularPoseError("G is not positive definite at some pose (singular pose)") from None
    X, Y = _nominal_parts(hexapod, kin, mp, nominal)
    X = np.broadcast_to(X, G.shape)
    Y = None if Y is None else np.broadcast_to(Y, G.shape)
    Gn_inv = nominal.mass_scale * X + (0 if Y is None else Y)
    lam = np.linalg.eigvalsh(_sym(np.swapaxes(C, -1, -2) @ Gn_inv @ C))  # spectrum of G G_n^-1

    n = len(ok)

    def full(a):
        out = np.full((n,) + a.shape[1:], np.nan)
        out[ok] = a
        return out

    rho, rho_loop, bounds, intervals = {}, {}, {}, {}
    for scheme in SCHEMES:
        rho[scheme] = full(inner_radius(lam, scheme).max(axis=1))
        ends = lam[:, [0, -1]] if lam.min() >= _loop_unimodal_from(scheme, gains, dt) else lam
        rho_loop[scheme] = full(loop_radius(ends, scheme, gains, dt).max(axis=1))
        for key, interval in ((scheme, stable_lambda_interval(scheme)),
                              (f"loop_{scheme}", stable_lambda_interval(scheme, gains, dt))):
            lo, hi = _k_interval(C, X, Y, interval)
            bounds[key] = (full(lo), full(hi))
            intervals[key] = interval
    return MarginMap(nominal, full(lam), rho, rho_loop, bounds, intervals)
