"""Verifying a copied results directory rebuilds the same robot: only URDF paths are replaced."""

from __future__ import annotations

from freefloat.io.verify_dir import _with_recorded_urdfs


def test_arms_on_a_bus_keep_everything_but_their_paths(tmp_path):
    left, right = tmp_path / "left.urdf", tmp_path / "right.urdf"
    left.write_text("<robot/>")
    right.write_text("<robot/>")
    copied = {
        "bus": {"mass": 500.0, "size": [1.0, 1.0, 1.0]},
        "arms": [
            {"urdf": "gone/left.urdf", "mount_position": [0.5, 0, 0], "prefix": "l_"},
            {"urdf": "gone/right.urdf", "mount_position": [-0.5, 0, 0], "prefix": "r_"},
        ],
    }
    recorded = {**copied, "arms": [{"urdf": str(left)}, {"urdf": str(right)}]}
    robot = _with_recorded_urdfs(copied, recorded)
    assert robot is not None and robot["bus"] == copied["bus"]
    assert [a["urdf"] for a in robot["arms"]] == [str(left), str(right)]
    assert [a["prefix"] for a in robot["arms"]] == ["l_", "r_"]


def test_one_urdf_on_a_bus_keeps_the_bus(tmp_path):
    arm = tmp_path / "arm.urdf"
    arm.write_text("<robot/>")
    copied = {"urdf": "gone.urdf", "bus": {"mass": 500.0}, "mount_position": [0.4, 0, 0.5]}
    robot = _with_recorded_urdfs(copied, {"urdf": str(arm)})
    assert robot == {**copied, "urdf": str(arm)}  # the bus is still there


def test_nothing_is_replaced_when_the_paths_still_resolve_or_the_record_does_not(tmp_path):
    arm = tmp_path / "arm.urdf"
    arm.write_text("<robot/>")
    assert _with_recorded_urdfs({"urdf": str(arm)}, {"urdf": "elsewhere.urdf"}) is None
    assert _with_recorded_urdfs({"urdf": "gone.urdf"}, {"urdf": "also/gone.urdf"}) is None
    assert _with_recorded_urdfs({"library": "seed_two_link"}, {}) is None
