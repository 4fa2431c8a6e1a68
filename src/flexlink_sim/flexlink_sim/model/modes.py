"""Euler–Bernoulli mode shapes of a link clamped at its hub.

A link of length ``L`` is clamped at ``x = 0`` and carries at ``x = L`` a point mass
``m_t`` and a rotary inertia ``J_t`` (both zero: clamped-free). Its transverse
vibration ``w(x, t) = φ(x) sin(ωt)`` obeys ``EI φ'''' = ρ ω² φ`` with

    φ(0) = 0,  φ'(0) = 0,
    EI φ''(L)  =  J_t ω² φ'(L)      (moment of the tip rotary inertia)
    EI φ'''(L) = -m_t ω² φ(L)       (shear of the tip mass)

With ``λ = βL``, ``β⁴ = ρω²/EI``, ``μ = m_t/(ρL)`` and ``ι = J_t/(ρL³)`` the tip
conditions become ``F₂ = ι λ³ F₁`` and ``F₃ = -μ λ F₀``, ``F_k = φ^{(k)}(L) (L/λ)^k``.

The eigenfunction is written in the basis ``cos λξ, sin λξ, e^{-λξ}, e^{-λ(1-ξ)}``
(``ξ = x/L``) instead of the textbook ``cosh - cos``, ``sinh - sin``: both span the
same space, but the textbook form cancels catastrophically (error ~ e^λ·eps) for high
modes, this one does not. The frequency equation is the determinant of the 4×4
boundary-condition matrix, whose roots are bracketed on a grid and refined with Brent's
method.

Normalisation: the generalised mass of each mode equals the link's own mass,
``∫₀ᴸ ρφ² dx + m_t φ(L)² + J_t φ'(L)² = ρL``; with no tip load this is ``∫₀ᴸ φ² dx = L``,
the classical normalisation (``|φ(L)| = 2`` for a clamped-free beam), so a modal
coordinate ``v`` is a deflection in metres. Sign: ``φ(L) > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.errors import ConfigurationError

__all__ = [
    "ModeShapeError",
    "ModeShapes",
    "clamped_mass_modes",
    "frequency_determinant",
    "gauss_legendre",
]

FloatArray = NDArray[np.float64]
ArrayLikeFloat = FloatArray | list[float] | float

_SCAN_START = 1e-2
_SCAN_STEP = 1e-2
_SCAN_LIMIT = 1e4


class ModeShapeError(ConfigurationError):
    """The mode-shape problem is ill-posed or its roots could not be found."""


def _basis(lam: float, xi: FloatArray, deriv: int) -> FloatArray:
    """Basis functions and their ``deriv``-th ξ-derivative divided by λ^deriv.

    Returns an array of shape ``(len(xi), 4)``.
    """
    c, s = np.cos(lam * xi), np.sin(lam * xi)
    e0 = np.exp(-lam * xi)
    e1 = np.exp(-lam * (1.0 - xi))
    trig = [(c, s), (-s, c), (-c, -s), (s, -c)][deriv % 4]
    return np.stack([trig[0], trig[1], (-1.0) ** deriv * e0, e1], axis=-1)


def _bc_matrix(lam: float, mu: float, iota: float) -> FloatArray:
    """The 4×4 boundary-condition matrix; its rows are scaled to order one."""
    zero = np.zeros(1)
    one = np.ones(1)
    b0 = _basis(lam, zero, 0)[0]
    b1 = _basis(lam, zero, 1)[0]
    t = [_basis(lam, one, k)[0] for k in range(4)]
    moment = (t[2] - iota * lam**3 * t[1]) / (1.0 + iota * lam**3)
    shear = (t[3] + mu * lam * t[0]) / (1.0 + mu * lam)
    return np.stack([b0, b1, moment, shear])


def frequency_determinant(lam: float, mu: float = 0.0, iota: float = 0.0) -> float:
    """Frequency function of the clamped-mass beam; zero at the eigenvalues λ = βL.

    Its sign changes are those of ``1 + cos λ cosh λ`` for ``μ = ι = 0``.
    """
    return float(np.linalg.det(_bc_matrix(lam, mu, iota)))


def _find_roots(n_modes: int, mu: float, iota: float) -> FloatArray:
    roots: list[float] = []
    a = _SCAN_START
    fa = frequency_determinant(a, mu, iota)
    while len(roots) < n_modes:
        b = a + _SCAN_STEP
        if b > _SCAN_LIMIT:
            raise ModeShapeError(f"found only {len(roots)} of {n_modes} roots below λ = {_SCAN_LIMIT}")
        fb = frequency_determinant(b, mu, iota)
        if fa == 0.0:
            roots.append(a)
        elif fa * fb < 0.0:
            roots.append(_bisect(a, b, fa, mu, iota))
        a, fa = b, fb
    return np.asarray(roots[:n_modes])


def _bisect(a: float, b: float, fa: float, mu: float, iota: float) -> float:
    """The eigenvalue in ``[a, b]``, where the frequency function changes sign, to the last
    bit: halved until the midpoint is an end (~50 halvings of one scan step, ~0.3 ms a root).
    Bisection, not scipy's brentq: importing scipy.optimize cost every node process ~0.4 s
    of its start-up, for a root found as exactly either way (tested against brentq)."""
    while True:
        m = 0.5 * (a + b)
        if not a < m < b:
            return m
        fm = frequency_determinant(m, mu, iota)
        if fm == 0.0:
            return m
        if (fm < 0.0) == (fa < 0.0):
            a, fa = m, fm
        else:
            b = m


def gauss_legendre(n: int, length: float) -> tuple[FloatArray, FloatArray]:
    """Gauss–Legendre nodes and weights on ``[0, length]``, ``n`` points each."""
    nodes, weights = np.polynomial.legendre.leggauss(n)
    return 0.5 * length * (nodes + 1.0), 0.5 * length * weights


@dataclass(frozen=True, eq=False)
class ModeShapes:
    """Assumed-mode shapes φ_k(x) of one link, ``k = 0 … n_modes-1``.

    Attributes:
        length: link length L [m].
        lambdas: eigenvalues λ_k = β_k L, shape ``(n_modes,)`` [-].
        coefficients: basis coefficients, shape ``(n_modes, 4)``.
        tip_mass_ratio: μ = m_t / (ρL) [-].
        tip_inertia_ratio: ι = J_t / (ρL³) [-].
    """

    length: float
    lambdas: FloatArray
    coefficients: FloatArray
    tip_mass_ratio: float = 0.0
    tip_inertia_ratio: float = 0.0
    _cache: dict[tuple[float, int], FloatArray] = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_modes(self) -> int:
        return int(self.lambdas.shape[0])

    def evaluate(self, x: ArrayLikeFloat, deriv: int = 0) -> FloatArray:
        """φ_k^{(deriv)}(x) for every mode, shape ``(len(x), n_modes)``, units m^-deriv."""
        if deriv not in (0, 1, 2, 3):
            raise ValueError(f"deriv must be 0..3, got {deriv}")
        xi = np.atleast_1d(np.asarray(x, dtype=float)) / self.length
        out = np.empty((xi.shape[0], self.n_modes))
        for k, lam in enumerate(self.lambdas):
            scale = (lam / self.length) ** deriv
            out[:, k] = scale * (_basis(float(lam), xi, deriv) @ self.coefficients[k])
        return out

    def at(self, x: float, deriv: int = 0) -> FloatArray:
        """φ_k^{(deriv)}(x) at one point, shape ``(n_modes,)``; cached."""
        key = (float(x), deriv)
        cached = self._cache.get(key)
        if cached is None:
            cached = self.evaluate(np.array([x]), deriv)[0]
            cached.setflags(write=False)
            self._cache[key] = cached
        return cached

    def slope_gram(self, x: ArrayLikeFloat, n_quad: int) -> FloatArray:
        """``∫₀ˣ φ′(ξ) φ′(ξ)ᵀ dξ`` at each abscissa, shape ``(len(x), n_modes, n_modes)``
        [1/m]: with it the axial shortening of the link's centreline at x due to bending
        is ``½ vᵀ S(x) v`` (the foreshortening the geometric stiffness comes from).
        Gauss–Legendre with ``n_quad`` nodes on each [0, x]."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        t, w = np.polynomial.legendre.leggauss(n_quad)
        nodes = 0.5 * xs[:, None] * (t[None, :] + 1.0)  # (P, n_quad)
        d1 = self.evaluate(nodes.ravel(), 1).reshape(xs.shape[0], n_quad, self.n_modes)
        weights = 0.5 * xs[:, None] * w[None, :]
        return np.asarray(np.einsum("pq,pqi,pqj->pij", weights, d1, d1), dtype=float)

    def frequencies_rad_s(self, density: float, flexural_rigidity: float) -> FloatArray:
        """Natural frequencies ω_k = λ_k² / L² · sqrt(EI/ρ) [rad/s]."""
        return np.asarray(
            self.lambdas**2 / self.length**2 * np.sqrt(flexural_rigidity / density), dtype=float
        )

    def boundary_residuals(self) -> FloatArray:
        """Residuals of the four boundary conditions, per mode, shape ``(n_modes, 4)``.

        Each residual is made dimensionless by the size of the terms it balances.
        """
        L = self.length
        res = np.empty((self.n_modes, 4))
        phi = [self.at(0.0, 0), self.at(0.0, 1)]
        tip = [self.at(L, d) for d in range(4)]
        for k, lam in enumerate(self.lambdas):
            b = lam / L
            res[k, 0] = phi[0][k]
            res[k, 1] = phi[1][k] / b
            # EI φ'' = J ω² φ'  ⇔  φ'' = ι λ⁴ φ' / L  (ω² = EI λ⁴ / (ρ L⁴), J = ι ρ L³)
            lhs, rhs = tip[2][k], self.tip_inertia_ratio * lam**4 * tip[1][k] / L
            res[k, 2] = (lhs - rhs) / (abs(lhs) + abs(rhs) + b**2)
            # EI φ''' = -m ω² φ  ⇔  φ''' = -μ λ⁴ φ / L³
            lhs, rhs = tip[3][k], -self.tip_mass_ratio * lam**4 * tip[0][k] / L**3
            res[k, 3] = (lhs - rhs) / (abs(lhs) + abs(rhs) + b**3)
        return res


def clamped_mass_modes(
    length: float,
    n_modes: int,
    tip_mass_ratio: float = 0.0,
    tip_inertia_ratio: float = 0.0,
) -> ModeShapes:
    """Mode shapes of a clamped beam with a tip mass and tip rotary inertia.

    Args:
        length: link length L [m], > 0.
        n_modes: number of modes, ≥ 1.
        tip_mass_ratio: μ = m_t / (ρL) ≥ 0 (0 for clamped-free).
        tip_inertia_ratio: ι = J_t / (ρL³) ≥ 0 (0 for clamped-free).
    """
    if not (np.isfinite(length) and length > 0.0):
        raise ModeShapeError(f"length must be finite and > 0, got {length}")
    if n_modes < 1:
        raise ModeShapeError(f"n_modes must be >= 1, got {n_modes}")
    for name, value in (("tip_mass_ratio", tip_mass_ratio), ("tip_inertia_ratio", tip_inertia_ratio)):
        if not (np.isfinite(value) and value >= 0.0):
            raise ModeShapeError(f"{name} must be finite and >= 0, got {value}")
    lambdas = _find_roots(n_modes, tip_mass_ratio, tip_inertia_ratio)
    coefficients = np.empty((n_modes, 4))
    n_quad = int(np.ceil(2.0 * lambdas[-1])) + 24
    xq, wq = gauss_legendre(n_quad, 1.0)
    for k, lam in enumerate(lambdas):
        _, _, vt = np.linalg.svd(_bc_matrix(float(lam), tip_mass_ratio, tip_inertia_ratio))
        c = vt[-1]
        phi_q = _basis(float(lam), xq, 0) @ c
        tip0 = float(_basis(float(lam), np.ones(1), 0)[0] @ c)
        tip1 = float(_basis(float(lam), np.ones(1), 1)[0] @ c) * lam  # dφ/dξ at ξ = 1
        gen_mass = float(wq @ phi_q**2) + tip_mass_ratio * tip0**2 + tip_inertia_ratio * tip1**2
        c = c / np.sqrt(gen_mass)
        if (tip0 if abs(tip0) > 1e-12 else tip1) < 0.0:
            c = -c
        coefficients[k] = c
    return ModeShapes(
        length=float(length),
        lambdas=lambdas,
        coefficients=coefficients,
        tip_mass_ratio=float(tip_mass_ratio),
        tip_inertia_ratio=float(tip_inertia_ratio),
    )
