"""Dynamics of the planar n-link flexible arm (seed Eqs. 5.3, 5.4, 5.42, 5.60).

    M(q) q̈ + F(q, q̇) + G(q) + D q̇ + K q = B τ − J(q)ᵀ F_c              (5.42)

with ``q = [θ, v]`` (N = n + Σ m_i), ``B = [I_n; 0]``, D and K acting on v only, and
``F_c`` the contact force the tip exerts on the environment (5.47), so the robot feels
``−F_c``. Two models:

* :class:`AssumedModesModel` (``deluca``, ``single``): M(q) is the Hessian in q̇ of the
  kinetic energy of the deformed links, hubs and payload (5.17). The distributed mass is
  integrated by Gauss–Legendre quadrature with enough nodes to be exact to rounding for
  the mode shapes used (the integrands are smooth; see ``quadrature_points``), so the
  arm is a set of point masses ``m_p`` at points ``p`` plus rotary inertias about the
  frame angles α = A q. Then, exactly,

      M = Σ m_p J_pᵀ J_p + Σ J_r a_r a_rᵀ,     F = Σ m_p J_pᵀ (J̇_p q̇),
      G = −Σ m_p J_pᵀ g,

  which is Lagrange's equation for that kinetic energy (the Coriolis/centrifugal vector
  equals C(q, q̇) q̇ with C from the Christoffel symbols of M; tests check both). These
  sums are precomputed once into constant tensors (:mod:`flexlink_sim.model.expansion`), so
  one evaluation is a few array operations, for one arm or a batch of B arms.
  K_i = EI ∫ φ_i''ᵀ φ_i'' dx and D_i = diag(2 ζ ω_k ρL) (ω_k of link i alone, mode
  shapes normalised to generalised mass ρL: ζ is the damping of each link's own modes,
  not of the assembled arm's; :mod:`flexlink_sim.model.modal` gives what the arm gets).

  With ``geometric_stiffness`` (an extension, not in the seed) each point sits at
  ``r_i + R(α_i)[x − ½ v_iᵀ S_i(x) v_i, φ_i(x)·v_i]``, S_i(x) = ∫₀ˣ φ_i′φ_i′ᵀ dξ (the
  axial foreshortening of the centreline), and M keeps every term of Σ m_p J_pᵀ J_p up
  to second order in v (the expansion's tensors gain those terms; O(v³) is dropped).
  Lagrange's equations then carry the geometric stiffness of the centrifugal load of
  everything beyond each section, which the linear-deformation model lacks (it softens
  as it spins); F, the energy and every kernel follow from M. Not with gravity.
* :class:`ConstantInertiaModel` (``book``): the seed's constant M, D, K (5.86), F = G = 0.

Errata handled here (see docs/errata.md): (5.42) prints the damping block as zero and
with a 4×2 shape; the damping D of (5.4) is kept. (5.4)'s claim F = 0 holds only for
the constant-inertia model; the assumed-modes model has full Coriolis/centrifugal terms.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.expansion import InertiaExpansion, cholesky_solve
from flexlink_sim.model.kinematics import Kinematics, PointSet
from flexlink_sim.model.modes import ModeShapes, clamped_mass_modes, gauss_legendre
from flexlink_sim.model.params import RobotParams

__all__ = [
    "ArmModel",
    "AssumedModesModel",
    "ConstantInertiaModel",
    "NonPhysicalModelWarning",
    "StateIndex",
    "build_model",
    "dynamics",
    "joint_dynamics",
    "link_mode_shapes",
]

FloatArray = NDArray[np.float64]


class NonPhysicalModelWarning(UserWarning):
    """A model was loaded as given although it cannot describe a physical arm."""


@dataclass(frozen=True)
class StateIndex:
    """Named slices of the state ``x = [θ, v, θ̇, v̇]`` (length 2N), as in (5.61)."""

    n_links: int
    n_coordinates: int

    @property
    def q(self) -> slice:
        return slice(0, self.n_coordinates)

    @property
    def qd(self) -> slice:
        return slice(self.n_coordinates, 2 * self.n_coordinates)

    @property
    def theta(self) -> slice:
        return slice(0, self.n_links)

    @property
    def v(self) -> slice:
        return slice(self.n_links, self.n_coordinates)

    @property
    def theta_dot(self) -> slice:
        return slice(self.n_coordinates, self.n_coordinates + self.n_links)

    @property
    def v_dot(self) -> slice:
        return slice(self.n_coordinates + self.n_links, 2 * self.n_coordinates)

    @property
    def size(self) -> int:
        return 2 * self.n_coordinates


def link_mode_shapes(params: RobotParams) -> tuple[ModeShapes, ...]:
    """Mode shapes of every link. For ``clamped_mass`` the tip load of link i is all
    that lies beyond it with the distal joints locked: the next hubs, the next links and
    the payload (mass, and rotary inertia about link i's tip)."""
    shapes = []
    n = params.n_links
    for i, link in enumerate(params.links):
        mu = iota = 0.0
        if params.mode_shapes == "clamped_mass":
            if link.density is None:
                raise ValueError(f"link {i + 1}: clamped_mass mode shapes need a density")
            mass, inertia, reach = 0.0, 0.0, 0.0  # about link i's tip, distal joints locked
            for j in range(i + 1, n):
                other = params.links[j]
                assert other.density is not None
                m_link = other.density * other.length
                # hub j at distance `reach`, link j from reach to reach + L_j (straight arm)
                inertia += params.hub_inertia[j] + params.hub_mass[j] * reach**2
                mass += params.hub_mass[j]
                inertia += other.density * ((reach + other.length) ** 3 - reach**3) / 3.0
                mass += m_link
                reach += other.length
            inertia += params.payload_inertia + params.payload_mass * reach**2
            mass += params.payload_mass
            m_link_i = link.density * link.length
            mu = mass / m_link_i
            iota = inertia / (m_link_i * link.length**2)
        shapes.append(clamped_mass_modes(link.length, link.n_modes, mu, iota))
    return tuple(shapes)


def quadrature_points(shapes: tuple[ModeShapes, ...]) -> int:
    """Gauss–Legendre nodes per link: exact to rounding for the integrands of M, F, K.

    The integrands are products of two mode shapes (or their derivatives) and x²; a
    product of modes with eigenvalues up to λ oscillates like cos(2λξ), and an n-point
    rule has error ~ (λ)^{2n} / (2n)!, below 1e-16 for n ≥ 2λ + 12.
    """
    lam = max(float(s.lambdas[-1]) for s in shapes)
    return int(np.ceil(2.0 * lam)) + 12


class ArmModel:
    """Common part of the arm models: layout, kinematics, D, K, B and the dynamics.

    Subclasses provide :meth:`mass_matrix`, :meth:`coriolis` and :meth:`gravity`.
    """

    def __init__(self, params: RobotParams, shapes: tuple[ModeShapes, ...]):
        self.params = params
        self.shapes = shapes
        self.kinematics = Kinematics([link.length for link in params.links], shapes)
        self.n_links = params.n_links
        self.n_coordinates = params.n_coordinates
        self.index = StateIndex(self.n_links, self.n_coordinates)
        N, n = self.n_coordinates, self.n_links
        self.input_matrix = np.zeros((N, n))
        self.input_matrix[:n, :n] = np.eye(n)
        self.damping = np.zeros((N, N))
        self.stiffness = np.zeros((N, N))
        self.warnings: list[str] = []
        #: the compiled kernels once :func:`flexlink_sim.compiled.dynamics.attach` attached
        #: them: one arm's M, h and joint dynamics then run compiled (a batch stays numpy)
        self.compiled: Any = None

    def kernel(self, name: str) -> Any:
        """The attached compiled kernels if ``name`` among them is warm, else None."""
        compiled = self.compiled
        return compiled if compiled is not None and compiled.has(name) else None

    def link_frequencies_hz(self) -> list[list[float]]:
        """Per link, the natural frequencies of that link's assumed-mode eigenproblem [Hz]."""
        raise NotImplementedError

    def _warn(self, message: str) -> None:
        self.warnings.append(message)
        warnings.warn(message, NonPhysicalModelWarning, stacklevel=3)

    # -- to be provided -------------------------------------------------------------
    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape ``(N, N)``."""
        raise NotImplementedError

    def coriolis(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """Coriolis and centrifugal vector F(q, q̇), shape ``(N,)`` [N·m or N]."""
        raise NotImplementedError

    def gravity(self, q: FloatArray) -> FloatArray:
        """Gravity vector G(q) (left-hand side of 5.60), shape ``(N,)``."""
        raise NotImplementedError

    def mass_matrix_and_bias(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """M(q) and the bias h = F(q, q̇) + G(q), shapes ``(N, N)`` and ``(N,)``."""
        return self.mass_matrix(q), self.coriolis(q, qd) + self.gravity(q)

    def kinetic_energy(self, q: FloatArray, qd: FloatArray) -> float:
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)

    def potential_energy(self, q: FloatArray) -> float:
        """Strain energy ½ qᵀ K q (5.18) plus gravitational energy [J]."""
        return 0.5 * float(q @ self.stiffness @ q)

    # -- shared ---------------------------------------------------------------------
    def energy(self, x: FloatArray) -> float:
        """Total mechanical energy E_kin + E_p of the state x [J]."""
        q, qd = x[self.index.q], x[self.index.qd]
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    def generalized_forces(
        self,
        q: FloatArray,
        tau: FloatArray,
        tip_force: FloatArray | None = None,
        tip_jacobian: FloatArray | None = None,
    ) -> FloatArray:
        """B τ − Jᵀ F_c: joint torques and the reaction of a tip contact force (5.42).
        ``tip_jacobian`` is J(q) when the caller has it already."""
        Q = self.input_matrix @ tau
        if tip_force is not None:
            if Q.ndim > 1:
                raise ValueError("contact forces are not supported for a batch of arms")
            J = self.kinematics.tip_jacobian(q) if tip_jacobian is None else tip_jacobian
            Q = Q - J.T @ tip_force
        return Q

    def accelerations(
        self,
        q: FloatArray,
        qd: FloatArray,
        tau: FloatArray,
        tip_force: FloatArray | None = None,
        tip_jacobian: FloatArray | None = None,
    ) -> FloatArray:
        """q̈ from (5.42), shape ``(N,)``; for a batch, q, q̇ ``(N, B)`` and τ ``(n, B)``
        give ``(N, B)``.

        Raises:
            numpy.linalg.LinAlgError: M(q) is singular (a batch: not positive definite).
        """
        M, h = self.mass_matrix_and_bias(q, qd)
        Q = self.generalized_forces(q, tau, tip_force, tip_jacobian)
        rhs = Q - h - self.damping @ qd - self.stiffness @ q
        return cholesky_solve(M, rhs) if M.ndim > 2 else np.asarray(np.linalg.solve(M, rhs), dtype=float)

    def tip_force(self, q: FloatArray, qd: FloatArray, contact: ContactSurface | None) -> FloatArray | None:
        """Contact force (5.47) of the tip on a surface, or ``None`` without one."""
        return self.tip_contact(q, qd, contact)[2]

    def tip_contact(
        self, q: FloatArray, qd: FloatArray, contact: ContactSurface | None
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Tip position, tip Jacobian and contact force (``None`` without a surface), from
        one kinematic evaluation."""
        p, J = self.tip(q)
        return p, J, (contact.force(p, J @ qd) if contact is not None else None)

    def tip(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tip position ``(2,)`` [m] and Jacobian ``(2, N)`` (:meth:`Kinematics.tip`),
        compiled once :meth:`compile` warmed ``tip``."""
        compiled = self.kernel("tip")
        if compiled is not None and np.ndim(q) == 1:
            p, J = compiled.tip(q)
            return p, J
        return self.kinematics.tip(q)


class ConstantInertiaModel(ArmModel):
    """The seed's model as published (5.4 with 5.86): constant M, D, K; F = G = 0."""

    def __init__(self, params: RobotParams):
        if params.constant is None:
            raise ValueError("constant_inertia model needs the constant matrices")
        super().__init__(params, link_mode_shapes(params))
        n = self.n_links
        self._M = np.array(params.constant.inertia, dtype=float)
        self._M.setflags(write=False)
        self.damping[n:, n:] = params.constant.damping
        self.stiffness[n:, n:] = params.constant.stiffness
        eig = np.linalg.eigvalsh(self._M)
        if eig[0] <= 0.0:
            negative = ", ".join(f"{e:.4g}" for e in eig[eig <= 0.0])
            self._warn(
                f"{params.name}: inertia matrix M is not positive definite (eigenvalues {negative} "
                "<= 0); it is not the inertia of a physical arm. Loaded as published."
            )
        # M is constant, so q̈ = M⁻¹(B τ − Jᵀ F_c) − M⁻¹D q̇ − M⁻¹K q with the products
        # formed once: one evaluation is a few matrix-vector products, not a solve
        inverse = np.linalg.inv(self._M)
        self._inverse = inverse
        self._inverse_damping = inverse @ self.damping
        self._inverse_stiffness = inverse @ self.stiffness

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        return self._M

    def accelerations(
        self,
        q: FloatArray,
        qd: FloatArray,
        tau: FloatArray,
        tip_force: FloatArray | None = None,
        tip_jacobian: FloatArray | None = None,
    ) -> FloatArray:
        """q̈ from (5.4): F = G = 0 and M constant."""
        Q = self.generalized_forces(q, tau, tip_force, tip_jacobian)
        qdd = self._inverse @ Q - self._inverse_damping @ qd - self._inverse_stiffness @ q
        return np.asarray(qdd, dtype=float)

    def coriolis(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        return np.zeros(np.shape(q))

    def gravity(self, q: FloatArray) -> FloatArray:
        return np.zeros(np.shape(q))

    def link_frequencies_hz(self) -> list[list[float]]:
        """Per link, the frequencies of its modes with the joints locked: eig(K_ii, M22_ii)."""
        out = []
        M22 = self._M[self.n_links :, self.n_links :]
        K22 = self.stiffness[self.n_links :, self.n_links :]
        for vs in self.kinematics.v_slices:
            s = slice(vs.start - self.n_links, vs.stop - self.n_links)
            w2 = np.linalg.eigvals(np.linalg.solve(M22[s, s], K22[s, s]))
            out.append(sorted(float(np.sqrt(abs(w.real))) / (2 * np.pi) for w in w2))
        return out


class AssumedModesModel(ArmModel):
    """Configuration-dependent M(q), F(q, q̇), G(q) from the kinetic energy (5.17)."""

    def __init__(self, params: RobotParams):
        super().__init__(params, link_mode_shapes(params))
        kin = self.kinematics
        n = self.n_links
        n_quad = quadrature_points(self.shapes)
        rules = [gauss_legendre(n_quad, link.length) for link in params.links]
        nodes, weights = [], []
        for i, (link, (x, w)) in enumerate(zip(params.links, rules, strict=True)):
            assert link.density is not None
            lumped = params.hub_mass[i + 1] if i + 1 < n else params.payload_mass
            nodes.append(x)
            weights.append(np.concatenate([link.density * w, [lumped]]))  # tip point last
        self._points: PointSet = kin.point_set(nodes)
        self._weights = tuple(weights)
        self._sqrt_weights = tuple(np.sqrt(w)[:, None, None] for w in weights)
        rot = np.zeros((self.n_coordinates, self.n_coordinates))
        A = kin.angle_map
        for i in range(n):
            rot += params.hub_inertia[i] * np.outer(A[i], A[i])
        rot += params.payload_inertia * np.outer(A[n], A[n])
        self._rotary_inertia = rot
        #: per link, ∫₀ˣ φ′φ′ᵀ at its points (tip last), with the geometric stiffness
        self._grams: tuple[FloatArray, ...] | None = None
        if params.geometric_stiffness:
            self._grams = tuple(
                s.slope_gram(x, n_quad) for s, x in zip(self.shapes, self._points.x, strict=True)
            )
        self.expansion = InertiaExpansion(kin, self._points, self._weights, rot, params.gravity, self._grams)
        self._omega = []
        for i, (link, shape, (x, w)) in enumerate(zip(params.links, self.shapes, rules, strict=True)):
            assert link.density is not None
            assert link.flexural_rigidity is not None
            d2 = shape.evaluate(x, 2)
            vs = kin.v_slices[i]
            self.stiffness[vs, vs] = link.flexural_rigidity * (d2.T * w) @ d2
            omega = shape.frequencies_rad_s(link.density, link.flexural_rigidity)
            self._omega.append(omega)
            self.damping[vs, vs] = np.diag(2.0 * link.damping_ratio * omega * link.density * link.length)

    def link_frequencies_hz(self) -> list[list[float]]:
        """Per link, the natural frequencies of its clamped(-mass) eigenproblem [Hz]."""
        return [[float(w) / (2 * np.pi) for w in omega] for omega in self._omega]

    def unit_payload_expansion(self) -> InertiaExpansion:
        """The part of M and h due to 1 kg at the last link's tip (the payload point), in
        the model's mode shapes: M and h are affine in the payload mass."""
        weights = [np.zeros_like(w) for w in self._weights]
        weights[-1][-1] = 1.0
        N = self.n_coordinates
        return InertiaExpansion(
            self.kinematics, self._points, weights, np.zeros((N, N)), self.params.gravity, self._grams
        )

    def point_sums(
        self, q: FloatArray, qd: FloatArray | None, mass: bool, bias: bool, gravity: bool
    ) -> tuple[FloatArray, FloatArray]:
        """The defining sums over the quadrature points and lumped masses: m_p J_pᵀ J_p
        (if ``mass``) and m_p J_pᵀ (a0_p [if bias] + [0, g] [if gravity]), i.e. M and
        h = F + G, for one arm (q ``(N,)``).

        The model evaluates the same quantities from :attr:`expansion` (~4× faster, and
        batched); this form is kept as the reference the tests hold it to.
        """
        _, jacobians, accels = self.kinematics.evaluate(self._points, q, qd if bias else None)
        N = self.n_coordinates
        M = self._rotary_inertia.copy() if mass else np.zeros((0, 0))
        h = np.zeros(N)
        g = self.params.gravity if gravity else 0.0
        for i, (J, w) in enumerate(zip(jacobians, self._weights, strict=True)):
            if mass:
                Jw = (J * self._sqrt_weights[i]).reshape(-1, N)
                M += Jw.T @ Jw
            if accels is not None or g != 0.0:
                acc = accels[i].copy() if accels is not None else np.zeros((w.shape[0], 2))
                acc[:, 1] += g
                h += np.einsum("p,pkj,pk->j", w, J, acc)
        return M, h

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape ``(N, N)`` (``(N, N, B)`` for q ``(N, B)``)."""
        return self.expansion.mass_matrix(q)

    def coriolis(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        _, h = self.expansion.mass_matrix_and_bias(q, qd)
        return h - self.expansion.gravity_vector(q)

    def gravity(self, q: FloatArray) -> FloatArray:
        return self.expansion.gravity_vector(q)

    def mass_matrix_and_bias(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """M(q) and h = F(q, q̇) + G(q), shapes ``(N, N)`` and ``(N,)`` (a batch: q, q̇
        ``(N, B)`` give ``(N, N, B)`` and ``(N, B)``); compiled for one arm once
        :meth:`compile` warmed it, else the expansion (the reference)."""
        compiled = self.kernel("mass_matrix_and_bias")
        if compiled is not None and np.ndim(q) == 1:
            M, h = compiled.mass_matrix_and_bias(q, qd)
            return M, h
        return self.expansion.mass_matrix_and_bias(q, qd)

    def potential_energy(self, q: FloatArray) -> float:
        V = super().potential_energy(q)
        if self.params.gravity != 0.0:
            positions, _, _ = self.kinematics.evaluate(self._points, q)
            for p, w in zip(positions, self._weights, strict=True):
                V += self.params.gravity * float(w @ p[:, 1])
        return V


def build_model(params: RobotParams) -> ArmModel:
    """The model a preset asks for."""
    if params.physical:
        return AssumedModesModel(params)
    return ConstantInertiaModel(params)


def dynamics(
    t: float,
    x: FloatArray,
    u: FloatArray,
    model: ArmModel,
    contact: ContactSurface | None = None,
) -> FloatArray:
    """State derivative ẋ = [q̇, q̈] of ``x = [q, q̇]`` under joint torques ``u`` [N·m].

    Usable as ``solve_ivp(dynamics, span, x0, args=(u, model))`` and by
    :func:`flexlink_sim.model.integrators.rk4_step` alike.

    Args:
        t: time [s] (the model is time-invariant; kept for the solver interface).
        x: state, shape ``(2N,)``, or ``(2N, B)`` for B arms (solve_ivp's ``vectorized``
            layout); the result has the same shape.
        u: joint torques, shape ``(n,)`` or ``(n, B)``.
        model: the arm.
        contact: optional compliant surface (5.47).
    """
    idx = model.index
    q, qd = x[idx.q], x[idx.qd]
    tau = np.asarray(u, dtype=float)
    if contact is not None and x.ndim > 1:
        raise ValueError("contact is not supported for a batch of arms")
    if contact is None:
        return np.concatenate([qd, model.accelerations(q, qd, tau)])
    _, J, force = model.tip_contact(q, qd, contact)
    return np.concatenate([qd, model.accelerations(q, qd, tau, force, J)])


def joint_dynamics(model: ArmModel, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The joint rows of the dynamics solved for θ̈: θ̈ = f + g τ with g = N11, the joint
    block of M⁻¹ (the seed's N, 5.64), at (q, q̇); f (n,) and g (n×n). For a batch of B arms,
    q, q̇ ``(N, B)`` give f ``(n, B)`` and g ``(n, n, B)`` (``(n, n)`` if M is constant)."""
    n = model.n_links
    if np.ndim(q) == 1:
        if isinstance(model, ConstantInertiaModel):  # M constant: N11 and f from M⁻¹ formed once
            N_joint = model._inverse[:n]
            rhs = -model.damping @ qd - model.stiffness @ q
            return np.asarray(N_joint @ rhs), np.asarray(N_joint[:, :n])
        compiled = model.kernel("joint_dynamics")
        if compiled is not None:
            f, g = compiled.joint_dynamics(q, qd)
            return f, g
    M, h = model.mass_matrix_and_bias(q, qd)
    rhs = -h - model.damping @ qd - model.stiffness @ q
    if M.ndim == 2:
        N_joint = np.linalg.solve(M, np.eye(model.n_coordinates))[:n]
        return np.asarray(N_joint @ rhs), np.asarray(N_joint[:, :n])
    # a batch: M X = [B_in | rhs] gives N11 = X[:n, :n] and f = X[:n, n]
    columns = np.concatenate(
        [
            np.broadcast_to(model.input_matrix[..., None], (*model.input_matrix.shape, q.shape[-1])),
            rhs[:, None],
        ],
        axis=1,
    )
    X = cholesky_solve(M, columns)
    return X[:n, n], X[:n, :n]
