"""Scene value type and the ``nanonav.scene/1`` file: round trips and every validation rule."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scene_cases import edit, rejects

from nanonav.world.scenes import (
    D_SAFE,
    FORMAT,
    MAX_DEPTH,
    MAX_SIZE_MM,
    Box,
    Scene,
    SceneError,
    Sphere,
    atomic_write_text,
    from_dict,
    to_dict,
)

GOOD: dict[str, Any] = {
    "format": "nanonav.scene/1",
    "size": 100.0,
    "obstacles": [
        {"type": "sphere", "center": [40.0, 52.0, 47.5], "radius": 5.0},
        {"type": "box", "min": [10.0, 10.0, 10.0], "max": [22.0, 18.0, 25.0]},
    ],
    "start": [5.0, 5.0, 5.0],
    "goal": [95.0, 90.0, 85.0],
    "meta": {"kind": "mixed", "difficulty": "difficult", "seed": 7},
}


def edited(path: str, value: Any = None, *, delete: bool = False) -> dict[str, Any]:
    """A copy of GOOD with one field (``a.b[2].c`` style path) replaced or removed."""
    return edit(GOOD, path, value, delete=delete)


def test_the_design_example_loads() -> None:
    scene = from_dict(GOOD)
    assert scene.size == (100.0, 100.0, 100.0)
    assert scene.spheres == (Sphere((40.0, 52.0, 47.5), 5.0),)
    assert scene.boxes == (Box((10.0, 10.0, 10.0), (22.0, 18.0, 25.0)),)
    assert scene.meta == GOOD["meta"]
    assert scene.straight_distance == pytest.approx(np.linalg.norm([90.0, 85.0, 80.0]))
    assert scene.n_obstacles == 2
    obs = scene.obstacles()
    assert obs.n_spheres == 1 and obs.n_boxes == 1 and not obs.batched


# ------------------------------------------------------------------ round trips

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6)


@st.composite
def scenes(draw) -> Scene:
    size = draw(st.one_of(
        st.floats(5.0, MAX_SIZE_MM).map(lambda s: (s, s, s)),
        st.tuples(*[st.floats(5.0, MAX_SIZE_MM)] * 3),
    ))
    spheres = draw(st.lists(
        st.builds(Sphere, st.tuples(finite, finite, finite), st.floats(1e-9, 1e3)), max_size=4
    ))
    boxes = []
    for lo, ext in draw(st.lists(
        st.tuples(st.tuples(finite, finite, finite),
                  st.tuples(*[st.floats(1e-6, 1e3)] * 3)), max_size=4
    )):
        hi = tuple(a + e for a, e in zip(lo, ext, strict=True))
        if all(h > a for a, h in zip(lo, hi, strict=True)):
            boxes.append(Box(lo, hi))
    start = draw(st.tuples(*[st.floats(0.0, 1.0)] * 3))
    goal = draw(st.tuples(*[st.floats(0.0, 1.0)] * 3))
    scene = Scene(
        size,
        tuple(spheres),
        tuple(boxes),
        # start and goal keep d_safe from the walls (the clearance rule)
        tuple(D_SAFE + (s - 2 * D_SAFE) * x for s, x in zip(size, start, strict=True)),
        tuple(D_SAFE + (s - 2 * D_SAFE) * x for s, x in zip(size, goal, strict=True)),
        draw(st.dictionaries(st.text(max_size=5), st.one_of(finite, st.text(max_size=5)),
                             max_size=3)),
    )
    try:
        return scene.validate()
    except SceneError:  # start or goal landed inside an obstacle
        return Scene(size, (), (), scene.start, scene.goal, scene.meta)


@settings(max_examples=80, deadline=None)
@given(scene=scenes())
def test_json_round_trip_is_exact(scene: Scene) -> None:
    text = scene.to_json()
    back = Scene.from_json(text)
    assert back == scene
    assert back.meta == scene.meta
    assert back.to_json() == text  # and stable
    # Bit-exact floats, not merely approximately equal.
    for a, b in zip(to_dict(back)["obstacles"], to_dict(scene)["obstacles"], strict=True):
        assert json.dumps(a) == json.dumps(b)


def test_save_and_load(tmp_path: Path) -> None:
    scene = from_dict(GOOD)
    path = tmp_path / "deep" / "scene.json"
    scene.save(path)
    assert Scene.load(path) == scene
    assert Scene.load(str(path)).meta == GOOD["meta"]
    assert json.loads(path.read_text())["format"] == FORMAT
    assert os.listdir(path.parent) == ["scene.json"]  # no temp files left
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask


def test_size_list_and_scalar() -> None:
    scene = from_dict({**edited("size", [100.0, 95.0, 90]), "obstacles": []})
    assert scene.size == (100.0, 95.0, 90.0)
    assert to_dict(scene)["size"] == [100.0, 95.0, 90.0]
    assert to_dict(from_dict(edited("size", [100, 100, 100])))["size"] == 100.0


def test_numpy_values_in_meta_are_written_as_json(tmp_path: Path) -> None:
    scene = Scene((10.0,) * 3, (), (), (2.0,) * 3, (8.0,) * 3, {"seed": np.int64(3),
                  "w": np.array([1.5, 2.0])})
    assert json.loads(scene.to_json())["meta"] == {"seed": 3, "w": [1.5, 2.0]}
    with pytest.raises(SceneError, match=r"^meta:"):
        Scene((10.0,) * 3, (), (), (2.0,) * 3, (8.0,) * 3, {"x": object()}).to_json()


def test_an_invalid_scene_is_never_written(tmp_path: Path) -> None:
    bad = Scene((10.0,) * 3, (Sphere((1.0, 1.0, 1.0), 2.0),), (), (1.0,) * 3, (9.0,) * 3)
    with pytest.raises(SceneError, match=r"^start:"):
        bad.save(tmp_path / "bad.json")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SceneError, match=r"^goal\[1\]: must be finite"):
        Scene((10.0,) * 3, (), (), (1.0,) * 3, (9.0, float("nan"), 9.0)).to_json()


# ------------------------------------------------------------------ validation rules


@pytest.mark.parametrize(
    "field", ["format", "size", "obstacles", "start", "goal"]
)
def test_missing_top_level_field(field: str) -> None:
    msg = rejects(edited(field, delete=True), field)
    assert "missing" in msg


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ("obstacles[0].radius", "obstacles[0].radius"),
        ("obstacles[0].center", "obstacles[0].center"),
        ("obstacles[1].min", "obstacles[1].min"),
        ("obstacles[1].max", "obstacles[1].max"),
        ("obstacles[1].type", "obstacles[1].type"),
    ],
)
def test_missing_obstacle_field(path: str, field: str) -> None:
    assert "missing" in rejects(edited(path, delete=True), field)


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        ("size", "100", "size"),
        ("size", True, "size"),
        ("size", None, "size"),
        ("size", [100.0, 100.0], "size"),
        ("size", [100.0, "a", 100.0], "size[1]"),
        ("size", {"L": 100}, "size"),
        ("obstacles", {"type": "sphere"}, "obstacles"),
        ("obstacles[0]", [1, 2, 3], "obstacles[0]"),
        ("obstacles[0].radius", "5", "obstacles[0].radius"),
        ("obstacles[0].radius", [5.0], "obstacles[0].radius"),
        ("obstacles[0].center", [1.0, 2.0], "obstacles[0].center"),
        ("obstacles[0].center", "40,52,47", "obstacles[0].center"),
        ("obstacles[1].min", [10.0, False, 10.0], "obstacles[1].min[1]"),
        ("obstacles[1].type", "cylinder", "obstacles[1].type"),
        ("start", [5.0, 5.0], "start"),
        ("start", [5.0, 5.0, "5"], "start[2]"),
        ("goal", 95.0, "goal"),
        ("meta", ["kind"], "meta"),
    ],
)
def test_wrong_types(path: str, value: Any, field: str) -> None:
    msg = rejects(edited(path, value), field)
    assert "must be" in msg or "unknown" in msg, msg  # says what was expected


def test_not_an_object_and_not_json() -> None:
    rejects([GOOD], "scene")
    with pytest.raises(SceneError, match=r"^scene: not valid JSON"):
        Scene.from_json("{'format': 1}")


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ("size", "size"),
        ("obstacles[0].radius", "obstacles[0].radius"),
        ("obstacles[0].center[2]", "obstacles[0].center[2]"),
        ("obstacles[1].max[0]", "obstacles[1].max[0]"),
        ("start[0]", "start[0]"),
        ("goal[1]", "goal[1]"),
    ],
)
@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf"), 10**400])
def test_non_finite_numbers(path: str, field: str, value: float) -> None:
    msg = rejects(edited(path, value), field)
    assert "finite" in msg


@pytest.mark.parametrize("radius", [0.0, -1.0, -1e-300])
def test_radius_must_be_positive(radius: float) -> None:
    assert "> 0" in rejects(edited("obstacles[0].radius", radius), "obstacles[0].radius")


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("delta", [0.0, -3.0])
def test_box_extent_must_be_positive(axis: int, delta: float) -> None:
    lo = GOOD["obstacles"][1]["min"][axis]
    msg = rejects(edited(f"obstacles[1].max[{axis}]", lo + delta), f"obstacles[1].max[{axis}]")
    assert "extent" in msg


@pytest.mark.parametrize("size", [0.0, -100.0, [100.0, 0.0, 100.0]])
def test_size_must_be_positive(size: Any) -> None:
    field = "size[1]" if isinstance(size, list) else "size"
    assert "> 0" in rejects(edited("size", size), field)


@pytest.mark.parametrize("end", ["start", "goal"])
@pytest.mark.parametrize(
    "where", [[-0.1, 5.0, 5.0], [5.0, 100.5, 5.0], [5.0, 5.0, 1e9]]
)
def test_start_and_goal_inside_the_workspace(end: str, where: list) -> None:
    assert "outside the workspace" in rejects(edited(end, where), end)


def test_start_and_goal_need_d_safe_from_the_walls_and_obstacles() -> None:
    # On a wall every planner could only answer no_path: refused by the clearance rule.
    assert "0 mm from a wall" in rejects(edited("start", [0.0, 0.0, 0.0]), "start")
    assert "d_safe = 2 mm" in rejects(edited("goal", [100.0, 100.0, 100.0]), "goal")
    assert "1.5 mm from" in rejects(edited("goal", [50.0, 98.5, 50.0]), "goal")
    assert "1 mm from" in rejects(edited("start", [40.0, 52.0, 41.5]), "start")  # sphere
    assert from_dict(edited("goal", [98.0, 98.0, 98.0])).goal == (98.0, 98.0, 98.0)
    scene = from_dict({**edited("size", [100.0, 50.0, 20.0]), "goal": [98.0, 48.0, 18.0]})
    assert scene.goal == (98.0, 48.0, 18.0)
    rejects({**edited("size", [100.0, 50.0, 20.0]), "goal": [100.0, 50.0, 20.5]}, "goal")


@pytest.mark.parametrize("end", ["start", "goal"])
@pytest.mark.parametrize(
    "where",
    [
        [40.0, 52.0, 47.5],  # sphere centre
        [44.9, 52.0, 47.5],  # just inside the sphere
        [45.0, 52.0, 47.5],  # on the sphere surface
        [15.0, 15.0, 15.0],  # inside the box
        [22.0, 15.0, 15.0],  # on a box face
        [22.0, 18.0, 25.0],  # on a box corner
    ],
)
def test_start_and_goal_not_inside_an_obstacle(end: str, where: list) -> None:
    assert "inside" in rejects(edited(end, where), end)


def test_unknown_format() -> None:
    assert "unknown format" in rejects(edited("format", "nanonav.scene/3"), "format")
    rejects(edited("format", 1), "format")
    # A file of another format fails on the format, not on the keys it does not know.
    newer = {**edited("format", "nanonav.scene/3"), "lights": []}
    assert "unknown format" in rejects(newer, "format")


def test_unknown_keys_are_errors() -> None:
    msg = rejects({**GOOD, "obstacle": []}, "obstacle")
    assert "unknown field" in msg and "obstacles" in msg  # lists what is allowed
    rejects(edited("obstacles[0].radus", 5.0), "obstacles[0].radus")
    rejects(edited("obstacles[1].centre", [1.0, 2.0, 3.0]), "obstacles[1].centre")
    rejects(edited("obstacles[0].min", [1.0, 2.0, 3.0]), "obstacles[0].min")  # box key on a sphere


def test_meta_is_optional_and_free_form() -> None:
    scene = from_dict(edited("meta", delete=True))
    assert scene.meta == {}
    assert "meta" not in json.loads(scene.to_json())
    assert from_dict(edited("meta", {"nested": {"a": [1, 2]}})).meta == {"nested": {"a": [1, 2]}}


def test_obstacles_may_overlap_and_touch_walls() -> None:
    data = edited("obstacles", [
        {"type": "box", "min": [0.0, 0.0, 30.0], "max": [100.0, 10.0, 40.0]},
        {"type": "sphere", "center": [50.0, 5.0, 35.0], "radius": 8.0},
        {"type": "sphere", "center": [100.0, 100.0, 100.0], "radius": 8.0},
    ])
    assert from_dict(data).n_obstacles == 3


def test_load_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="cannot read"):
        Scene.load(tmp_path / "missing.json")
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(SceneError, match="UTF-8"):
        Scene.load(tmp_path / "bin.json")
    with pytest.raises(SceneError, match="cannot read"):
        Scene.load(tmp_path)


# ------------------------------------------------------------------ atomic writes


def test_atomic_write_leaves_the_old_file_when_writing_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "scene.json"
    target.write_text("old\n")

    def broken_fsync(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="No space"):
        atomic_write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["scene.json"]  # the temp file is gone

    def broken_replace(src: str, dst: str) -> None:
        raise OSError(1, "Operation not permitted")

    monkeypatch.undo()
    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError):
        from_dict(GOOD).save(target)
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["scene.json"]


def test_atomic_write_replaces_and_creates(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b.txt"
    atomic_write_text(target, "one\n")
    atomic_write_text(str(target), "two ü\n")
    assert target.read_text(encoding="utf-8") == "two ü\n"
    assert os.listdir(target.parent) == ["b.txt"]


# ------------------------------------------------------------------ hostile files


def _from_text(text: str) -> str:
    with pytest.raises(SceneError) as info:
        Scene.from_json(text)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_a_duplicate_key_is_refused_naming_it() -> None:
    text = json.dumps(GOOD)[:-1] + ', "size": -5, "size": 100}'
    assert _from_text(text) == "size: duplicate key (give each field once)"
    nested = json.dumps(GOOD).replace('"radius": 5.0', '"radius": 5.0, "radius": 6.0')
    assert _from_text(nested).startswith("obstacles[0].radius: duplicate key")


def test_deep_nesting_is_refused_in_one_line() -> None:
    for depth in (MAX_DEPTH + 1, 1000, 100_000):
        meta = "[" * depth + "]" * depth
        text = json.dumps(GOOD)[:-1] + f', "extra": {meta}}}'
        assert "nested" in _from_text(text)


@pytest.mark.parametrize("digits", [400, 5000, 100_000])
def test_a_number_with_thousands_of_digits_names_its_field(digits: int) -> None:
    text = json.dumps(GOOD).replace('"radius": 5.0', f'"radius": {"9" * digits}')
    msg = _from_text(text)
    assert msg == f"obstacles[0].radius: must be finite, got a {digits}-digit number"


@pytest.mark.parametrize(("literal", "shown"), [("1e999", "1e999"), ("NaN", "nan"),
                                                ("-Infinity", "-inf")])
def test_non_finite_numbers_in_meta_are_refused(literal: str, shown: str) -> None:
    text = json.dumps(GOOD).replace('"seed": 7', f'"seed": {literal}')
    assert _from_text(text) == f"meta.seed: must be finite, got {shown}"


@pytest.mark.parametrize("size", [MAX_SIZE_MM * 1.001, 1e9, [100.0, 100.0, 1e9]])
def test_a_workspace_larger_than_the_limit_is_refused(size: Any) -> None:
    field = "size[2]" if isinstance(size, list) else "size"
    assert f"must be <= {MAX_SIZE_MM:g} mm" in rejects(edited("size", size), field)


def test_an_episode_budget_that_would_never_end_is_refused() -> None:
    from nanonav.world.conditions.limits import MAX_LIMIT_LENGTHS

    data = {**GOOD, "format": "nanonav.scene/2", "limits": {"step_lengths": 1e300}}
    assert "must be <= 100" in rejects(data, "limits.step_lengths")
    data["limits"] = {"step_lengths": MAX_LIMIT_LENGTHS, "energy_lengths": 10}
    assert from_dict(data).limits.step_lengths == MAX_LIMIT_LENGTHS
