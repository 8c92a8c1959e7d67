"""The solution of one NLP on one mesh: node values, interpolants, costates, cost terms."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._core.status import Status
from freefloat.collocation import interpolation_matrix
from freefloat.mesh import Mesh
from freefloat.nlp import NLPResult
from freefloat.transcription import Discretisation, PhaseLayout, PhaseValues, Transcription
from freefloat.transcription.blocks import COSTATE, END_COSTATE


@dataclass(frozen=True)
class PhaseSolution:
    """One phase of a solution.

    Attributes
    ----------
    name : str
    state_names, control_names : tuple of str
    t0, tf : float
    parameters : ndarray, shape (n_parameters,)
    time : ndarray, shape (n_state_points,)
        Times of the state points.
    states : ndarray, shape (n_state_points, n_states)
    node_time : ndarray, shape (n_nodes,)
        Times of the collocation nodes.
    controls : ndarray, shape (n_nodes, n_controls)
    costates : ndarray, shape (n_nodes, n_states)
        Costate estimates at the nodes from the defect multipliers (Garg et al., Automatica
        46(11), 2010, for LGR; Benson et al., JGCD 29(6), 2006, for LG).
    final_costate : ndarray, shape (n_states,)
        Costate estimate at ``tf``.
    integrals : dict of str to float
        Value of each Lagrange integral.
    mayer : float
        Value of the Mayer term.
    mesh : Mesh
    layout : PhaseLayout
    control_bounds : (ndarray, ndarray) or None
        Lower and upper bounds of the controls: :meth:`control` projects the control
        polynomials onto them (the admissible control between the nodes).
    """

    name: str
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    t0: float
    tf: float
    parameters: np.ndarray
    time: np.ndarray
    states: np.ndarray
    node_time: np.ndarray
    controls: np.ndarray
    costates: np.ndarray
    final_costate: np.ndarray
    integrals: dict[str, float]
    mayer: float
    mesh: Mesh
    layout: PhaseLayout = field(repr=False)
    discretisation: Discretisation = field(repr=False)
    scheme: object = field(repr=False)
    control_bounds: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def values(self) -> PhaseValues:
        """The node values as :class:`~freefloat.transcription.PhaseValues`."""
        return PhaseValues(self.t0, self.tf, self.states, self.controls, self.parameters)

    def normalised(self, t: np.ndarray | float) -> np.ndarray:
        """Normalised phase time ``s in [0, 1]`` of absolute times ``t``."""
        return (_times(t, f"phase '{self.name}': t") - self.t0) / (self.tf - self.t0)

    def state(self, t: np.ndarray | float) -> np.ndarray:
        """States at times ``t`` from each interval's state polynomial, shape ``(len(t), nx)``."""
        return self.state_at(np.atleast_1d(self.normalised(t)))

    def control(self, t: np.ndarray | float, *, admissible: bool = True) -> np.ndarray:
        """Controls at times ``t`` from each interval's control polynomial through its nodes.

        Between bang-bang nodes the polynomial overshoots the bounds; ``admissible`` (default)
        projects it onto them: the control the error estimates, the between-node check and
        the simulation use. ``admissible=False`` gives the raw polynomial.
        """
        return self.control_at(np.atleast_1d(self.normalised(t)), admissible=admissible)

    def costate(self, t: np.ndarray | float) -> np.ndarray:
        """Costates at times ``t``, interpolated through each interval's nodes."""
        return self._node_interpolant(self.costates, np.atleast_1d(self.normalised(t)))

    def state_at(self, s: np.ndarray) -> np.ndarray:
        """States at normalised times ``s``."""
        s = _times(s, f"phase '{self.name}': s")
        out = np.empty((s.size, self.states.shape[1]))
        which = self.mesh.interval_of(s)
        for k in np.unique(which):
            mask = which == k
            ps = self.scheme.points(self.mesh.degrees[k])  # type: ignore[attr-defined]
            tau = self.mesh.to_tau(int(k), s[mask])
            basis = interpolation_matrix(ps.support, tau)
            out[mask] = basis @ self.states[self.discretisation.interval_state_points[k]]
        return out

    def control_at(self, s: np.ndarray, *, admissible: bool = True) -> np.ndarray:
        """Controls at normalised times ``s`` (projected onto their bounds unless
        ``admissible=False``, as :meth:`control`)."""
        raw = self._node_interpolant(self.controls, _times(s, f"phase '{self.name}': s"))
        if not admissible or self.control_bounds is None:
            return raw
        return np.clip(raw, self.control_bounds[0], self.control_bounds[1])

    def _node_interpolant(self, table: np.ndarray, s: np.ndarray) -> np.ndarray:
        out = np.empty((s.size, table.shape[1]))
        which = self.mesh.interval_of(s)
        for k in np.unique(which):
            mask = which == k
            ps = self.scheme.points(self.mesh.degrees[k])  # type: ignore[attr-defined]
            tau = self.mesh.to_tau(int(k), s[mask])
            basis = interpolation_matrix(ps.nodes, tau)
            out[mask] = basis @ table[self.discretisation.interval_nodes[k]]
        return out


@dataclass(frozen=True)
class Solution:
    """The solution of a transcribed problem on one set of meshes.

    Attributes
    ----------
    status : Status
    message : str
    objective : float
        Value of the objective ``J``, unscaled.
    phases : tuple of PhaseSolution
    nlp : NLPResult
        IPOPT's raw result (iterations, time, multipliers, statistics).
    transcription : Transcription
    """

    status: Status
    message: str
    objective: float
    phases: tuple[PhaseSolution, ...]
    nlp: NLPResult = field(repr=False)
    transcription: Transcription = field(repr=False)

    def phase(self, name: str | int = 0) -> PhaseSolution:
        """A phase by name or index.

        Raises
        ------
        ProblemDefinitionError
            For an index out of range or a name no phase has; the message lists the phases.
        """
        n = len(self.phases)
        if isinstance(name, int | np.integer) and not isinstance(name, bool):
            if -n <= name < n:
                return self.phases[name]
        elif isinstance(name, str):
            for p in self.phases:
                if p.name == name:
                    return p
        raise ProblemDefinitionError(
            describe(
                "solution: phase",
                f"a phase name in {[p.name for p in self.phases]} or an index in [{-n}, {n})",
                name,
                "e.g. solution.phase(0).",
            )
        )


def _times(value: object, where: str) -> np.ndarray:
    """``value`` as a float array of times, or our error naming ``where``."""
    try:
        times = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # "a", {}, ragged lists
        raise ProblemDefinitionError(
            describe(where, "a number or an array of numbers (times)", value, "e.g. 0.5.")
        ) from None
    return times


def build_solution(transcription: Transcription, result: NLPResult) -> Solution:
    """Turn IPOPT's result on ``transcription`` into a :class:`Solution`."""
    layout = transcription.layout
    values = layout.unpack(result.z)
    phases = []
    objective = 0.0
    for phase, play, disc, v in zip(
        transcription.problem.phases,
        layout.phases,
        transcription.discretisations,
        values,
        strict=True,
    ):
        integrals, mayer = _cost_terms(phase, disc, v)
        objective += mayer + sum(integrals.values())
        costates, final = _costates(play, disc, result.lam_g)
        if transcription.problem.maximize:  # IPOPT minimized -J: its multipliers are of -J
            costates, final = -costates, -final
        duration = v.tf - v.t0
        phases.append(
            PhaseSolution(
                name=phase.name,
                state_names=phase.state_names,
                control_names=phase.control_names,
                t0=v.t0,
                tf=v.tf,
                parameters=v.parameters,
                time=v.t0 + duration * disc.state_s,
                states=v.states,
                node_time=v.t0 + duration * disc.node_s,
                controls=v.controls,
                costates=costates,
                final_costate=final,
                integrals=integrals,
                mayer=mayer,
                mesh=play.mesh,
                layout=play,
                discretisation=disc,
                scheme=transcription.scheme,
                control_bounds=(
                    np.array([c.bounds[0] for c in phase.controls], dtype=float),
                    np.array([c.bounds[1] for c in phase.controls], dtype=float),
                ),
            )
        )
    return Solution(
        status=result.status,
        message=result.message,
        objective=float(objective),
        phases=tuple(phases),
        nlp=result,
        transcription=transcription,
    )


def _cost_terms(phase, disc: Discretisation, v: PhaseValues) -> tuple[dict[str, float], float]:
    """Mayer value and each Lagrange integral, evaluated numerically from the node values."""
    f = phase.functions
    duration = v.tf - v.t0
    n = disc.node_s.size
    integrals: dict[str, float] = {}
    if f.integral_names:
        t_nodes = v.t0 + duration * disc.node_s
        _, _, integrands = f.continuous.map(n)(
            t_nodes[None, :], v.states[disc.node_state_points].T, v.controls.T, v.parameters
        )
        weights = np.asarray(disc.quadrature.sum(axis=0)).ravel() * duration
        totals = np.asarray(integrands) @ weights
        integrals = {name: float(val) for name, val in zip(f.integral_names, totals, strict=True)}
    mayer, _ = f.boundary(v.t0, v.states[0], v.tf, v.states[-1], v.parameters)
    return integrals, float(mayer)


def _costates(
    layout: PhaseLayout, disc: Discretisation, lam_g: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Costates at the nodes and at ``tf`` from the defect (and end-state) multipliers.

    With defects ``D X - (dt/dtau) f = 0`` divided by the state scale and IPOPT's Lagrangian
    ``f + lam^T g``, stationarity in the controls gives ``lambda_i = -nu_i / w_i`` (LGR), and
    ``lambda_i = -(nu_i / w_i + mu_k)`` (LG, with ``mu_k`` the multiplier of interval ``k``'s
    end-state quadrature), where ``nu`` are the multipliers of the unscaled defects. The blocks
    say which rows hold them: the ``"costate"`` block (the defects) and, where the scheme has
    one, the ``"end_costate"`` block, whose last multiplier gives ``lambda(tf)``; without it,
    ``lambda(tf)`` comes from the defects through the final point's column of ``D``.
    """
    nu = _multipliers(layout, COSTATE, lam_g)
    assert nu is not None  # every phase has defects
    costates = -nu / disc.node_weights[:, None]
    mu = _multipliers(layout, END_COSTATE, lam_g)
    if mu is None:
        final = -(disc.differentiation[:, -1].T @ nu).ravel()
    else:
        costates = costates - mu[disc.node_interval]
        final = -mu[-1]
    return costates, np.asarray(final).ravel()


def _multipliers(layout: PhaseLayout, transfer: str, lam_g: np.ndarray) -> np.ndarray | None:
    """Multipliers of the phase's block with this transfer rule, unscaled, one row per entry
    (None if the phase has no such block)."""
    block = layout.with_transfer(transfer)
    if block is None:
        return None
    values = lam_g[block.rows].reshape(block.n_entries, layout.n_states)
    return values / layout.state_scale


__all__ = ["PhaseSolution", "Solution", "build_solution"]
