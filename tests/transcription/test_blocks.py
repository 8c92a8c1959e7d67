"""The constraint blocks: one ordered list per phase that covers g and carries its bounds."""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat.transcription import transcribe

SCHEMES = [
    pytest.param(ff.Radau(), id="radau"),
    pytest.param(ff.Radau(control_continuity=True), id="radau-cc"),
    pytest.param(ff.Gauss(), id="gauss"),
]
MESH = ff.Mesh((0.0, 0.2, 0.7, 1.0), (3, 5, 4))


def _rich_problem() -> ff.Problem:
    """Two phases: path constraints and an event in the first, free overlapping times in the
    second (so ``tf - t0 >= 0``), and a linkage."""
    burn = ff.Phase(
        "burn",
        states=[
            ff.State("x", bounds=(-10.0, 10.0), initial=0.0),
            ff.State("v", bounds=(-5.0, 5.0)),
        ],
        controls=[ff.Control("u", bounds=(-1.0, 1.0)), ff.Control("w", bounds=(0.0, 2.0))],
        dynamics=lambda t, x, u, p: [x[1], u[0] + u[1]],
        path_constraints=[
            ff.PathConstraint("box", lambda t, x, u, p: ca.vertcat(x[0] + u[0], u[1]), (-3, 3))
        ],
        boundary_constraints=[ff.BoundaryConstraint("gap", lambda t0, x0, tf, xf, p: xf[0] - 1)],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        t0=(0.0, 0.5),
        tf=(1.0, 3.0),
    )
    coast = ff.Phase(
        "coast",
        states=[ff.State("x", bounds=(-10.0, 10.0)), ff.State("v", bounds=(-5.0, 5.0))],
        controls=[ff.Control("u", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: [x[1], u[0]],
        t0=(1.0, 3.0),
        tf=(2.0, 5.0),
    )
    return ff.Problem([burn, coast], [ff.Linkage.continuity("burn", "coast")])


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_blocks_tile_g_in_order_and_carry_its_bounds(scheme):
    tr = transcribe(_rich_problem(), [MESH, ff.Mesh.uniform(2, 3)], scheme)
    blocks = tr.layout.blocks
    assert blocks[0].rows.start == 0
    assert all(a.rows.stop == b.rows.start for a, b in itertools.pairwise(blocks))
    assert blocks[-1].rows.stop == tr.nlp.n_constraints
    np.testing.assert_array_equal(np.concatenate([b.lower for b in blocks]), tr.nlp.lbg)
    np.testing.assert_array_equal(np.concatenate([b.upper for b in blocks]), tr.nlp.ubg)
    for block in blocks:
        assert block.size % block.row_map.n_components == 0, block.name


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_scheme_contributes_its_own_blocks_after_the_defects(scheme):
    tr = transcribe(_rich_problem(), [MESH, ff.Mesh.uniform(2, 3)], scheme)
    burn = tr.layout.phases[0]
    own = {"gauss": ["gauss_end_state"], "radau": []}[scheme.kind]
    if getattr(scheme, "control_continuity", False):
        own = ["control_continuity"]
    assert [b.name for b in burn.blocks] == ["defects", *own, "path", "events"]
    assert [b.name for b in tr.layout.phases[1].blocks] == ["defects", *own, "time_order"]
    assert [b.name for b in tr.layout.linkage_blocks] == ["linkage:continuity_burn_coast"]
    path = burn.block("path")
    assert path is not None and path.row_map.entries == "node"
    assert path.row_map.labels == ("path constraint 'box[0]'", "path constraint 'box[1]'")


def test_boundary_blocks_are_left_to_casadi_and_node_blocks_are_not():
    tr = transcribe(_rich_problem(), [MESH, ff.Mesh.uniform(2, 3)], ff.Gauss())
    kinds = {b.name: b.is_boundary for b in tr.layout.blocks}
    assert kinds["events"] and kinds["linkage:continuity_burn_coast"]
    assert not kinds["defects"] and not kinds["gauss_end_state"] and not kinds["path"]
    assert not kinds["time_order"]  # linear: its Jacobian is constant
