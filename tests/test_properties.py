"""Property tests: the generator over random units, bad parameters, the state bins.

Bounded (``max_examples`` ≤ 40 each, no deadline) so the file runs in a few
seconds.  What they pin down:

- any valid unit and N in 1..12 gives a URDF that yourdfpy validates and PyBullet
  loads with N revolute joints at the right limits and spacing;
- any invalid parameter, through every entry point (``UnitSpec``, ``load_spec``,
  ``urdf_text``, ``RobotConfig``/``load_config``, ``PhysicsConfig``), raises the
  package's own :class:`SnakeBulletError`, never a raw PyBullet, lxml, numpy or
  ``TypeError``;
- :func:`training.learner.encoding.bin_index` with the paper's edges puts every value in
  exactly one region, agrees with ``numpy.histogram`` inside the edges, sends
  everything else (±inf, NaN) to "else", and is monotone in each axis.
"""

from __future__ import annotations

import io
import math
import tempfile
from pathlib import Path

import numpy as np
import pybullet
import pytest
import yourdfpy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pybullet_utils.bullet_client import BulletClient

from snake_bullet.errors import SnakeBulletError
from snake_bullet.robot.generator import load_spec, urdf_text
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import FRICTION_MODELS, PhysicsConfig
from training.learner.config import EncodingConfig, RobotConfig, load_config
from training.learner.encoding import StateEncoder, bin_index

BOUNDED = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
PAPER = EncodingConfig()
ORDER = ("distance", "direction", "angle")  # the axes of StateEncoder.index
AXES = {
    "distance": PAPER.distance_edges,
    "direction": PAPER.direction_edges,
    "angle": PAPER.angle_edges,
}


@pytest.fixture(scope="module")
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()


# -- valid units -------------------------------------------------------------------------
@st.composite
def valid_units(draw: st.DrawFn) -> UnitSpec:
    link = draw(st.floats(0.02, 2.0))
    return UnitSpec(
        link_length=link,
        radius=link / 2 * draw(st.floats(0.02, 0.98)),
        mass=draw(st.floats(0.001, 50.0)),
        joint_limit_deg=draw(st.floats(0.1, 179.9)),
        effort=draw(st.floats(0.01, 1000.0)),
        velocity=draw(st.floats(0.01, 100.0)),
    )


@BOUNDED
@given(spec=valid_units(), units=st.integers(1, 12))
def test_valid_units_give_a_urdf_yourdfpy_validates_and_pybullet_loads(
    bullet: BulletClient, spec: UnitSpec, units: int
):
    text = urdf_text(spec, units)
    model = yourdfpy.URDF.load(
        io.BytesIO(text.encode("utf-8")), load_meshes=False, build_scene_graph=True
    )
    assert model.validate(), model.errors
    assert model.num_dofs == units
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "snake.urdf"
        path.write_text(text, encoding="utf-8")
        body = bullet.loadURDF(str(path), [0.0, 0.0, 1.0])
    try:
        assert bullet.getNumJoints(body) == units
        limit = math.radians(spec.joint_limit_deg)
        for index in range(units):
            info = bullet.getJointInfo(body, index)
            assert info[1].decode() == f"joint_{index + 1}"
            assert info[2] == pybullet.JOINT_REVOLUTE
            assert info[8] == pytest.approx(-limit, abs=1e-9)
            assert info[9] == pytest.approx(limit, abs=1e-9)
            # one link length behind the parent's frame = half a link behind its centre of mass
            assert info[14][0] == pytest.approx(-spec.link_length / 2, rel=1e-9)
    finally:
        bullet.removeBody(body)


# -- invalid parameters ------------------------------------------------------------------
NOT_POSITIVE = st.sampled_from([0.0, -0.0, -1.0, -1e-9, math.nan, math.inf, -math.inf])
NOT_A_NUMBER = st.sampled_from([None, "0.2", True, False, [0.2], {"x": 1}, b"1"])
POSITIVE_FIELDS = ("link_length", "radius", "mass", "joint_limit_deg", "effort", "velocity")


@st.composite
def invalid_unit_overrides(draw: st.DrawFn) -> dict[str, object]:
    """One broken field (the others valid), in one of the ways a field can be wrong."""
    kind = draw(st.sampled_from(["not-positive", "not-a-number", "radius", "limit", "rgba"]))
    if kind == "not-positive":
        return {draw(st.sampled_from(POSITIVE_FIELDS)): draw(NOT_POSITIVE)}
    if kind == "not-a-number":
        return {draw(st.sampled_from(POSITIVE_FIELDS)): draw(NOT_A_NUMBER)}
    if kind == "radius":  # at least half the link length
        link = draw(st.floats(0.02, 2.0))
        return {"link_length": link, "radius": link / 2 * draw(st.floats(1.0, 10.0))}
    if kind == "limit":
        return {"joint_limit_deg": draw(st.floats(180.0, 1e6))}
    bad_rgba = st.sampled_from([5, "red", (1.0, 0.0), (0.1, 0.2, 0.3, 1.5), (math.nan,) * 4])
    return {"rgba": draw(bad_rgba)}


BAD_UNITS = st.sampled_from([0, -1, -12, 2.5, "3", True, None, np.int64(0), math.nan])


@BOUNDED
@given(overrides=invalid_unit_overrides(), units=st.integers(1, 12))
def test_invalid_unit_parameters_raise_the_package_error(overrides, units):
    with pytest.raises(SnakeBulletError):
        urdf_text(UnitSpec(**overrides), units)  # type: ignore[arg-type]
    if None in overrides.values():  # None means "keep the unit file's value" below
        return
    with pytest.raises(SnakeBulletError):
        urdf_text(UnitSpec().with_overrides(**overrides), units)
    if "rgba" not in overrides:  # the CLI/config surface: the four geometric fields
        geometric = {k: v for k, v in overrides.items() if k in POSITIVE_FIELDS[:4]}
        if geometric:
            with pytest.raises(SnakeBulletError):
                load_spec(**geometric)
            with pytest.raises(SnakeBulletError):
                RobotConfig(units=units, **geometric)  # type: ignore[arg-type]
            with pytest.raises(SnakeBulletError):
                load_config(**{f"robot.{k}": v for k, v in geometric.items()})


@BOUNDED
@given(units=BAD_UNITS)
def test_invalid_unit_counts_raise_the_package_error(units):
    with pytest.raises(SnakeBulletError, match="units"):
        urdf_text(UnitSpec(), units)  # type: ignore[arg-type]
    with pytest.raises(SnakeBulletError, match=r"robot\.units"):
        RobotConfig(units=units)  # type: ignore[arg-type]


PHYSICS_FIELDS = (
    "mu_tangential",
    "mu_lateral",
    "hz",
    "solver_iterations",
    "solver_iterations_per_unit",
    "control_dt",
    "move_duration",
    "settle_duration",
    "gravity",
    "position_gain",
    "velocity_gain",
    "coulomb_time_constant",
)


@BOUNDED
@given(
    name=st.sampled_from(PHYSICS_FIELDS),
    value=st.one_of(NOT_A_NUMBER, st.sampled_from([-1.0, math.nan, math.inf, -math.inf])),
)
def test_invalid_physics_raise_the_package_error(name, value):
    with pytest.raises(SnakeBulletError, match=name):
        PhysicsConfig(**{name: value})


@BOUNDED
@given(value=st.one_of(NOT_A_NUMBER, st.text(max_size=8)))
def test_invalid_friction_models_raise_the_package_error(value):
    assume(value not in FRICTION_MODELS)
    with pytest.raises(SnakeBulletError, match="friction"):
        PhysicsConfig(friction=value)  # type: ignore[arg-type]


# -- the state bins ----------------------------------------------------------------------
def _regions_containing(edges: tuple[float, ...], value: float) -> list[int]:
    """Brute force: every bin whose interval holds ``value`` (last bin closed)."""
    last = len(edges) - 2
    return [
        i
        for i in range(len(edges) - 1)
        if edges[i] <= value < edges[i + 1] or (i == last and value == edges[-1])
    ]


def _values(edges: tuple[float, ...]) -> st.SearchStrategy[float]:
    lo, hi = edges[0], edges[-1]
    span = hi - lo
    return st.one_of(
        st.floats(lo - span, hi + span),
        st.sampled_from(edges),  # exactly on an edge
        st.sampled_from([math.nan, math.inf, -math.inf, math.nextafter(hi, math.inf)]),
        st.floats(allow_nan=True, allow_infinity=True),
    )


@settings(max_examples=40, deadline=None)
@given(data=st.data(), axis=st.sampled_from(sorted(AXES)))
def test_every_value_is_in_exactly_one_region(data, axis):
    edges = AXES[axis]
    value = data.draw(_values(edges), label="value")
    index = bin_index(edges, value)
    containing = _regions_containing(edges, value)
    assert 0 <= index <= len(edges) - 1  # the regions are 0..len(edges)-1, the last is "else"
    if containing:
        assert containing == [index]
        assert np.histogram([value], bins=np.asarray(edges))[0].tolist() == [
            int(i == index) for i in range(len(edges) - 1)
        ]
    else:
        assert index == len(edges) - 1  # "else": below, above, NaN


@settings(max_examples=40, deadline=None)
@given(data=st.data(), axis=st.sampled_from(sorted(AXES)))
def test_bins_are_monotone_inside_the_edges(data, axis):
    edges = AXES[axis]
    inside = st.floats(edges[0], edges[-1])
    a, b = sorted((data.draw(inside, label="a"), data.draw(inside, label="b")))
    assert bin_index(edges, a) <= bin_index(edges, b)


@settings(max_examples=40, deadline=None)
@given(
    distance=st.floats(0.0, 2.5),
    direction=st.floats(-90.0, 90.0),
    angle=st.floats(-25.0, 25.0),
    step=st.floats(0.0, 5.0),
    axis=st.sampled_from([0, 1, 2]),
    history=st.integers(0, 510),
)
def test_state_index_is_monotone_in_each_axis_and_unravels(
    distance, direction, angle, step, axis, history
):
    encoder = StateEncoder(PAPER, 2)
    point = [distance, direction, angle]
    moved = list(point)
    moved[axis] = min(moved[axis] + step, AXES[ORDER[axis]][-1])
    a = encoder.index(*point, history)
    b = encoder.index(*moved, history)
    assert a <= b
    assert encoder.unravel(a)[axis] <= encoder.unravel(b)[axis]
    assert encoder.unravel(a)[3] == history
    assert [encoder.unravel(a)[k] for k in range(3) if k != axis] == [
        encoder.unravel(b)[k] for k in range(3) if k != axis
    ]
