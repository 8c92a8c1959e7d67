"""The documented layout of the NLP a transcription builds.

The decision vector ``z`` is the concatenation, phase after phase, of

====================  ==============================  =========================================
block                 size                            order
====================  ==============================  =========================================
states                ``n_x * n_state_points``        point-major: ``x_0(p0), ..., x_{nx-1}(p0),
                                                      x_0(p1), ...``
controls              ``n_u * n_nodes``               node-major, like the states
t0 (if free)          1
tf (if free)          1
parameters            ``n_p``
====================  ==============================  =========================================

and every entry is scaled: the NLP sees ``(v - shift) / scale``.

State points: Radau: the LGR points of every interval, then the phase's final point (the ``+1``
point of each interval is the first point of the next). Gauss: for every interval its ``-1`` point
followed by its LG points, then the phase's final point (each interval's end state, reached by
quadrature, is the next interval's ``-1`` point).

The constraint vector ``g`` is, phase after phase, the phase's list of named constraint blocks
(:class:`~freefloat.transcription.blocks.ConstraintBlock`, in this order): ``"defects"``
(collocation defects, ``n_x * n_nodes``, node-major, divided by the state scale), the scheme's
own blocks (Gauss: ``"gauss_end_state"``, the end-point quadrature constraints,
``n_x * n_intervals``; Radau with the option: ``"control_continuity"``,
``n_u * (n_intervals - 1)``), ``"path"`` (``n_path * n_nodes``, node-major), ``"time_order"``
(``tf - t0 >= 0`` when the times are free and their ranges overlap), ``"events"``; then one
``"linkage:<name>"`` block per linkage. A block that would have no rows is left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from freefloat.mesh import Mesh
from freefloat.transcription.blocks import (
    CONTROL_CONTINUITY,
    DEFECTS,
    END_STATE,
    EVENTS,
    PATH,
    TIME_ORDER,
    ConstraintBlock,
)


@dataclass(frozen=True)
class PhaseLayout:
    """Where one phase's variables and constraints sit in ``z`` and ``g``, and its scaling.

    Attributes
    ----------
    name : str
        Phase name.
    mesh : Mesh
    scheme : str
        ``"radau"`` or ``"gauss"``.
    n_states, n_controls, n_parameters : int
    state_s : ndarray, shape (n_state_points,)
        Normalised time of each state point.
    node_s : ndarray, shape (n_nodes,)
        Normalised time of each collocation node.
    node_interval : ndarray of int, shape (n_nodes,)
        Interval of each node.
    node_state_points : ndarray of int, shape (n_nodes,)
        State point at each node.
    node_weights : ndarray, shape (n_nodes,)
        Quadrature weight of each node on its reference interval ``[-1, 1]``.
    interval_state_points : tuple of ndarray
        For each interval, the state points of its support (``N_k + 1`` indices).
    interval_nodes : tuple of slice
        For each interval, its nodes.
    states, controls, parameters : slice
        Blocks of ``z``.
    t0, tf : int or None
        Index in ``z`` of a free time, else None.
    t0_value, tf_value : float
        The fixed value (meaningful only when the time is fixed).
    state_scale, state_shift, control_scale, control_shift, parameter_scale, parameter_shift
        : ndarray
    time_scale, time_shift : float
        Scaling of free times.
    blocks : tuple of ConstraintBlock
        The phase's blocks of ``g``, in order (see :meth:`block`, :meth:`rows`).
    """

    name: str
    mesh: Mesh
    scheme: str
    n_states: int
    n_controls: int
    n_parameters: int
    state_s: np.ndarray
    node_s: np.ndarray
    node_interval: np.ndarray
    node_state_points: np.ndarray
    node_weights: np.ndarray
    interval_state_points: tuple[np.ndarray, ...]
    interval_nodes: tuple[slice, ...]
    states: slice
    controls: slice
    parameters: slice
    t0: int | None
    tf: int | None
    t0_value: float
    tf_value: float
    state_scale: np.ndarray
    state_shift: np.ndarray
    control_scale: np.ndarray
    control_shift: np.ndarray
    parameter_scale: np.ndarray
    parameter_shift: np.ndarray
    time_scale: float
    time_shift: float
    blocks: tuple[ConstraintBlock, ...]

    @property
    def n_state_points(self) -> int:
        """Number of state points."""
        return int(self.state_s.size)

    @property
    def n_nodes(self) -> int:
        """Number of collocation nodes."""
        return int(self.node_s.size)

    def block(self, name: str) -> ConstraintBlock | None:
        """The block called ``name``, or None if this phase has none."""
        return next((b for b in self.blocks if b.name == name), None)

    def with_transfer(self, transfer: str) -> ConstraintBlock | None:
        """The first block whose multipliers move by ``transfer`` (see
        :data:`~freefloat.transcription.blocks.TRANSFERS`), or None."""
        return next((b for b in self.blocks if b.transfer == transfer), None)

    def rows(self, name: str) -> slice:
        """Rows in ``g`` of the block called ``name`` (empty if this phase has none)."""
        block = self.block(name)
        return slice(0, 0) if block is None else block.rows

    @property
    def defects(self) -> slice:
        """Rows of the collocation defects."""
        return self.rows(DEFECTS)

    @property
    def quadrature(self) -> slice:
        """Rows of the Gauss end-point quadrature constraints (empty for Radau)."""
        return self.rows(END_STATE)

    @property
    def control_continuity(self) -> slice:
        """Rows of the control-continuity constraints (empty unless asked for)."""
        return self.rows(CONTROL_CONTINUITY)

    @property
    def path(self) -> slice:
        """Rows of the path constraints."""
        return self.rows(PATH)

    @property
    def time_order(self) -> slice:
        """Row of ``tf - t0 >= 0`` (empty when not needed)."""
        return self.rows(TIME_ORDER)

    @property
    def events(self) -> slice:
        """Rows of the event (boundary) constraints."""
        return self.rows(EVENTS)

    def unpack(self, z: np.ndarray) -> PhaseValues:
        """Physical (unscaled) values of this phase in the decision vector ``z``."""
        x = z[self.states].reshape(self.n_state_points, self.n_states)
        u = z[self.controls].reshape(self.n_nodes, self.n_controls)
        p = z[self.parameters]
        t0 = self.t0_value if self.t0 is None else z[self.t0] * self.time_scale + self.time_shift
        tf = self.tf_value if self.tf is None else z[self.tf] * self.time_scale + self.time_shift
        return PhaseValues(
            t0=float(t0),
            tf=float(tf),
            states=x * self.state_scale + self.state_shift,
            controls=u * self.control_scale + self.control_shift,
            parameters=p * self.parameter_scale + self.parameter_shift,
        )

    def pack(self, values: PhaseValues, z: np.ndarray) -> None:
        """Write physical ``values`` of this phase, scaled, into ``z`` (in place)."""
        z[self.states] = ((values.states - self.state_shift) / self.state_scale).ravel()
        z[self.controls] = ((values.controls - self.control_shift) / self.control_scale).ravel()
        z[self.parameters] = (values.parameters - self.parameter_shift) / self.parameter_scale
        if self.t0 is not None:
            z[self.t0] = (values.t0 - self.time_shift) / self.time_scale
        if self.tf is not None:
            z[self.tf] = (values.tf - self.time_shift) / self.time_scale


@dataclass(frozen=True)
class PhaseValues:
    """Physical values of one phase on its discretisation.

    Attributes
    ----------
    t0, tf : float
    states : ndarray, shape (n_state_points, n_states)
    controls : ndarray, shape (n_nodes, n_controls)
    parameters : ndarray, shape (n_parameters,)
    """

    t0: float
    tf: float
    states: np.ndarray
    controls: np.ndarray
    parameters: np.ndarray


@dataclass(frozen=True)
class NLPLayout:
    """Layout of the whole NLP: one :class:`PhaseLayout` per phase, then the linkages.

    Attributes
    ----------
    phases : tuple of PhaseLayout
    linkage_blocks : tuple of ConstraintBlock
        The ``"linkage:<name>"`` block of each linkage, after every phase's blocks.
    n_variables, n_constraints : int
    """

    phases: tuple[PhaseLayout, ...]
    linkage_blocks: tuple[ConstraintBlock, ...]
    n_variables: int
    n_constraints: int

    @property
    def linkages(self) -> tuple[slice, ...]:
        """Rows in ``g`` of each linkage."""
        return tuple(b.rows for b in self.linkage_blocks)

    @property
    def blocks(self) -> tuple[ConstraintBlock, ...]:
        """Every block of ``g``, in order."""
        return tuple(b for p in self.phases for b in p.blocks) + self.linkage_blocks

    def unpack(self, z: np.ndarray) -> tuple[PhaseValues, ...]:
        """Physical values of every phase."""
        return tuple(p.unpack(z) for p in self.phases)

    def pack(self, values: tuple[PhaseValues, ...] | list[PhaseValues]) -> np.ndarray:
        """Scaled decision vector from physical values of every phase."""
        z = np.zeros(self.n_variables)
        for layout, v in zip(self.phases, values, strict=True):
            layout.pack(v, z)
        return z
