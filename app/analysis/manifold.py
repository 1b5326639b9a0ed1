r"""The post-impact manifold: where the step-to-step map lives, and a chart of it.

A post-impact state ``Z⁺ = (q1, Xc, q̇1, Ẋc)`` (10 coordinates, in the new stance leg's
labels) has the new stance foot pinned and still by construction, and the new swing foot
(the old stance foot) on the ground. So it lies on

.. math:: S^+ = \{ Z : h_{sw}(Z_1) = 0 \},

where ``h_sw`` is the swing foot's height. The velocities add no constraint: the impact
map sends the 5 velocities of the old pinned chain onto the 5 of the new one with rank 5
(``J_1 M^{-1} J_2^T`` is invertible), so ``S⁺`` has dimension 9.
:func:`impact_map_rank` checks it numerically at a touchdown.

:class:`PostImpactChart` is a chart of ``S⁺``: nine of the ten coordinates are free and the
tenth, a configuration coordinate (by default the one to which ``h_sw`` is most
sensitive), is solved by Newton's method so that the swing foot touches the ground.

The analyses perturb states by *component names* (:data:`COMPONENTS`): the ten entries of
``Z`` and two of their own, ``torso`` and ``torso_rate``, which turn the torso alone and
keep the legs still in space (``q1 += δ``, both hips ``−= δ``), as the walk-from-rest
scenario defines its initial torso rate. Those two keep the feet where they are, so they
never leave ``S⁺``; a perturbation of a configuration entry of ``Z`` is projected back
onto ``S⁺`` through another configuration coordinate.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rabbit_pin.conventions import NZ1, pinned_configuration, state_from_z
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import ParameterError, StateError
from rabbit_pin.impact import impact_z
from rabbit_pin.model import Biped

#: The entries of ``Z``, in order.
Z_NAMES = (
    "q1", "hip_st", "hip_sw", "knee_st", "knee_sw",
    "dq1", "dhip_st", "dhip_sw", "dknee_st", "dknee_sw",
)
#: Perturbation directions with the legs still in space: the torso alone turns.
TORSO_DIRECTIONS: Mapping[str, np.ndarray] = {
    "torso": np.array([1.0, -1.0, -1.0, 0, 0, 0, 0, 0, 0, 0]),
    "torso_rate": np.array([0, 0, 0, 0, 0, 1.0, -1.0, -1.0, 0, 0]),
}
#: Every name a perturbation may use: the entries of ``Z``, then ``torso``, ``torso_rate``.
COMPONENTS = (*Z_NAMES, *TORSO_DIRECTIONS)
#: Newton on the dependent coordinate stops below this swing-foot height [m].
HEIGHT_TOLERANCE = 1e-13
_MAX_NEWTON = 30


def component_direction(name: str) -> np.ndarray:
    """The unit change of ``Z`` (10,) that the component ``name`` stands for.

    Raises
    ------
    ParameterError
        ``name`` is not one of :data:`COMPONENTS`.
    """
    if name in TORSO_DIRECTIONS:
        return TORSO_DIRECTIONS[name].astype(float)
    if name not in Z_NAMES:
        raise ParameterError("component", name, f"must be one of {', '.join(COMPONENTS)}")
    d = np.zeros(2 * NZ1)
    d[Z_NAMES.index(name)] = 1.0
    return d


class PostImpactChart:
    """A chart of the post-impact manifold ``S⁺`` of one stance leg (module docstring).

    Parameters
    ----------
    biped
        The robot.
    stance
        True index of the stance leg whose labels ``Z`` is in.
    reference
        A state on (or near) ``S⁺``; the dependent coordinate is chosen there.
    dependent
        Index in ``Z`` (0 … 4) of the configuration coordinate that is solved; by default
        the one with the largest ``|∂h_sw/∂Z1|`` at ``reference``.

    Attributes
    ----------
    reference
        The state the chart was made at (10,).
    dependent
        The solved coordinate's index.
    free
        The other nine indices, in order: the chart's coordinates ``p = Z[free]``.
    """

    def __init__(
        self,
        biped: Biped,
        stance: int,
        reference: np.ndarray,
        dependent: int | None = None,
    ) -> None:
        self.biped = biped
        self.stance = int(stance)
        self.dyn = BipedDynamics(biped)
        self._data = biped.create_data()
        ref = np.array(reference, dtype=float)
        self.reference = ref
        if dependent is None:
            dependent = int(np.argmax(np.abs(self.height_gradient(ref[:NZ1]))))
        self.dependent = int(dependent)
        self.free = np.array([i for i in range(2 * NZ1) if i != self.dependent])

    # --- the swing foot's height --------------------------------------------------------
    def height(self, z1: np.ndarray) -> float:
        """Height of the swing foot over the ground at ``Z1`` [m]."""
        q, _ = pinned_configuration(self.biped, self._data, z1, self.stance)
        return float(self.dyn.foot_position(q, 1 - self.stance)[1])

    def height_gradient(self, z1: np.ndarray) -> np.ndarray:
        """``∂h_sw/∂Z1`` (5,) [m/rad]."""
        q, K_prime = pinned_configuration(self.biped, self._data, z1, self.stance)
        return self.dyn.contact_jacobian(q, 1 - self.stance)[0] @ K_prime

    # --- the chart ------------------------------------------------------------------------
    def project(self, z: np.ndarray, keep: tuple[int, ...] = ()) -> np.ndarray:
        """``z`` with one configuration coordinate changed so that ``h_sw = 0``.

        Parameters
        ----------
        z
            A state (10,).
        keep
            Indices that must not change; the solved coordinate is the chart's dependent
            one unless it is kept, and then the most sensitive one not kept.

        Raises
        ------
        StateError
            Newton's method does not bring the swing foot to the ground.
        """
        out = np.array(z, dtype=float)
        c = self.dependent
        if c in keep:
            grad = np.abs(self.height_gradient(out[:NZ1]))
            grad[list(i for i in keep if i < NZ1)] = -1.0
            c = int(np.argmax(grad))
        for _ in range(_MAX_NEWTON):
            h = self.height(out[:NZ1])
            if abs(h) < HEIGHT_TOLERANCE:
                return out
            out[c] -= h / self.height_gradient(out[:NZ1])[c]
        h = self.height(out[:NZ1])
        if abs(h) < 1e3 * HEIGHT_TOLERANCE and np.isfinite(h):
            return out  # Newton stalled at the level of rounding
        raise StateError(f"no post-impact state near {z!r}: the swing foot stays {h:.3e} m off")

    def embed(self, p: np.ndarray) -> np.ndarray:
        """The state of ``S⁺`` (10,) with chart coordinates ``p`` (9,)."""
        z = np.zeros(2 * NZ1)
        z[self.free] = p
        z[self.dependent] = self.reference[self.dependent]  # Newton's first guess
        return self.project(z)

    def coordinates(self, z: np.ndarray) -> np.ndarray:
        """The chart coordinates ``Z[free]`` (9,) of a state ``z`` (10,)."""
        return np.asarray(z, dtype=float)[self.free].copy()

    def perturb(self, z: np.ndarray, changes: Mapping[str, float]) -> np.ndarray:
        """``z`` moved by ``changes`` (component name → amount [rad, rad/s]), back on ``S⁺``.

        Raises
        ------
        ParameterError
            An unknown component name.
        StateError
            No state of ``S⁺`` is near the moved one.
        """
        out = np.array(z, dtype=float)
        keep: list[int] = []
        for name, amount in changes.items():
            out += float(amount) * component_direction(name)
            if name in Z_NAMES:
                keep.append(Z_NAMES.index(name))
        if all(name in TORSO_DIRECTIONS for name in changes):
            return out  # the legs did not move: the feet stay on the ground
        return self.project(out, tuple(keep))


def impact_map_rank(
    biped: Biped,
    z_pre: np.ndarray,
    stance: int,
    mu0: float,
    step: float = 1e-6,
) -> tuple[int, np.ndarray]:
    """Rank of the impact map with the relabeling, on the tangent space of the guard.

    The guard is the set of pre-impact states with the swing foot on the ground
    (dimension 9). Its tangent space at ``z_pre`` is the null space of ``∂h_sw/∂Z``;
    ``Δ`` (:func:`rabbit_pin.impact.impact_z`) is differentiated along it by central
    differences of size ``step``, and the rank is the number of singular values above
    ``1e-6`` times the largest. The rank is the dimension of the post-impact manifold
    ``S⁺`` near ``Δ(z_pre)``.

    Parameters
    ----------
    biped
        The robot.
    z_pre
        Pre-impact state (10,) in the labels of the stance leg of the step it ends.
    stance
        That stance leg (true index).
    mu0
        Friction coefficient (it does not change ``Δ``; the impact record needs it).
    step
        Difference step [rad, rad/s].

    Returns
    -------
    rank : int
    singular_values : ndarray (9,)
    """
    chart = PostImpactChart(biped, stance, z_pre)
    grad = np.zeros(2 * NZ1)
    grad[:NZ1] = chart.height_gradient(np.asarray(z_pre[:NZ1], dtype=float))
    _, _, vt = np.linalg.svd(grad[None, :])
    tangent = vt[1:].T  # (10, 9)
    dyn, data = chart.dyn, biped.create_data()

    def delta(z: np.ndarray) -> np.ndarray:
        try:
            q, v = state_from_z(biped, data, z, stance)
        except StateError as exc:  # pragma: no cover - finite inputs
            raise StateError(str(exc)) from None
        return impact_z(dyn, q, v, stance, mu0)[0]

    columns = [
        (delta(z_pre + step * t) - delta(z_pre - step * t)) / (2.0 * step) for t in tangent.T
    ]
    sv = np.linalg.svd(np.array(columns).T, compute_uv=False)
    return int(np.sum(sv > 1e-6 * sv[0])), sv


__all__ = [
    "COMPONENTS",
    "TORSO_DIRECTIONS",
    "Z_NAMES",
    "PostImpactChart",
    "component_direction",
    "impact_map_rank",
]
