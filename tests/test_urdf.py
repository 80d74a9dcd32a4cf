"""The generated URDF: structure, PyBullet view, byte stability, overrides, validation."""

from __future__ import annotations

import io
import itertools
import math
from pathlib import Path

import pybullet
import pytest
import yourdfpy
from pybullet_utils.bullet_client import BulletClient

from snake_bullet.errors import ConfigError, SnakeBulletError, URDFError
from snake_bullet.robot.generator import load_spec, urdf_text, validate_units, write_urdf
from snake_bullet.robot.unit import UnitSpec

UNITS = (1, 2, 3, 9, 30)
GOLDEN = Path(__file__).resolve().parents[1] / "urdf" / "snake_9.urdf"


def _parse(text: str) -> yourdfpy.URDF:
    # lxml refuses str input with an encoding declaration, so hand it bytes.
    return yourdfpy.URDF.load(
        io.BytesIO(text.encode("utf-8")), load_meshes=False, build_scene_graph=True
    )


@pytest.fixture
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()


def _load(client: BulletClient, text: str, tmp_path: Path) -> int:
    path = write_urdf(tmp_path / "snake.urdf", text)
    return client.loadURDF(str(path), [0.0, 0.0, 0.5])


# -- structure (yourdfpy) ----------------------------------------------------------------
@pytest.mark.parametrize("units", UNITS)
def test_generated_urdf_validates_with_the_right_structure(unit_spec: UnitSpec, units: int):
    model = _parse(urdf_text(unit_spec, units))
    assert model.validate(), model.errors
    assert model.num_dofs == units
    assert model.base_link == "link_0"
    assert [link.name for link in model.robot.links] == [f"link_{i}" for i in range(units + 1)]
    joints = model.robot.joints
    assert [j.name for j in joints] == [f"joint_{n}" for n in range(1, units + 1)]
    assert joints[0].parent == "link_0"
    for n, joint in enumerate(joints, start=1):
        assert (joint.type, joint.parent, joint.child) == ("revolute", f"link_{n - 1}", f"link_{n}")
        assert list(joint.axis) == [0.0, 0.0, 1.0]
        assert joint.origin[:3, 3] == pytest.approx([-unit_spec.link_length, 0.0, 0.0])
        assert joint.limit.lower == pytest.approx(-unit_spec.joint_limit_rad, abs=1e-11)
        assert joint.limit.upper == pytest.approx(unit_spec.joint_limit_rad, abs=1e-11)
    names = [link.name for link in model.robot.links] + [j.name for j in joints]
    assert len(names) == len(set(names))


# -- PyBullet's view ---------------------------------------------------------------------
@pytest.mark.parametrize("units", UNITS)
def test_pybullet_loads_joints_limits_and_link_lengths(
    unit_spec: UnitSpec, units: int, bullet: BulletClient, tmp_path: Path
):
    body = _load(bullet, urdf_text(unit_spec, units), tmp_path)
    assert bullet.getNumJoints(body) == units
    limit = unit_spec.joint_limit_rad
    half = unit_spec.link_length / 2
    for index in range(units):
        info = bullet.getJointInfo(body, index)
        assert info[1].decode() == f"joint_{index + 1}"
        assert info[2] == pybullet.JOINT_REVOLUTE
        assert info[8:10] == pytest.approx((-limit, limit), abs=1e-10)
        assert info[12].decode() == f"link_{index + 1}"
        # The joint sits one link length behind the parent's frame, i.e. half a link
        # behind the parent's centre of mass (PyBullet's parent frame).
        assert info[14] == pytest.approx((-half, 0.0, 0.0), abs=1e-12)
    # Straight shape at yaw 0: consecutive link frames are one link length apart along
    # −x, and joint 1 is half a link behind the head's centre.  (Link states pass
    # through single precision inside PyBullet: ~2e-8 m.)
    head_centre = bullet.getBasePositionAndOrientation(body)[0]
    frames = [s[4] for s in bullet.getLinkStates(body, list(range(units)))]
    assert frames[0] == pytest.approx(
        (head_centre[0] - half, head_centre[1], head_centre[2]), abs=1e-6
    )
    for front, back in itertools.pairwise(frames):
        assert math.dist(front, back) == pytest.approx(unit_spec.link_length, abs=1e-6)
        assert back[0] - front[0] == pytest.approx(-unit_spec.link_length, abs=1e-6)
    masses = [bullet.getDynamicsInfo(body, link)[0] for link in range(-1, units)]
    assert masses == pytest.approx([unit_spec.mass] * (units + 1))


# -- byte stability ----------------------------------------------------------------------
def test_text_is_byte_stable(unit_spec: UnitSpec):
    first = urdf_text(unit_spec, 9)
    assert first == urdf_text(unit_spec, 9)
    assert first == urdf_text(UnitSpec.from_urdf(), 9)


def test_golden_snake_9_matches_byte_for_byte():
    """``urdf/snake_9.urdf`` is ``urdf_text(UnitSpec.from_urdf(), 9)``; regenerate it with
    ``snake-bullet generate --units 9 --out urdf/snake_9.urdf`` after a deliberate change."""
    assert urdf_text(UnitSpec.from_urdf(), 9).encode("utf-8") == GOLDEN.read_bytes()


def test_write_urdf_writes_exactly_the_text(unit_spec: UnitSpec, tmp_path: Path):
    text = urdf_text(unit_spec, 3)
    path = write_urdf(tmp_path / "deeper" / "snake_3.urdf", text)
    assert path.read_bytes() == text.encode("utf-8")
    assert [p.name for p in path.parent.iterdir()] == ["snake_3.urdf"]  # no temp file left


# -- overrides ---------------------------------------------------------------------------
def test_overrides_change_the_right_values(tmp_path: Path, bullet: BulletClient):
    spec = load_spec(link_length=0.3, radius=0.05, mass=1.25, joint_limit_deg=30.0)
    assert spec == UnitSpec.from_urdf().with_overrides(
        link_length=0.3, radius=0.05, mass=1.25, joint_limit_deg=30.0
    )
    text = urdf_text(spec, 2)
    model = _parse(text)
    for link in model.robot.links:
        assert link.inertial.mass == pytest.approx(1.25)
        assert link.inertial.origin[:3, 3] == pytest.approx([-0.15, 0.0, 0.0])
        cylinder = link.collisions[0].geometry.cylinder
        assert (cylinder.radius, cylinder.length) == pytest.approx((0.05, 0.3))
        ixx, iyy, izz = spec.inertia_diagonal()
        assert link.inertial.inertia.diagonal() == pytest.approx([ixx, iyy, izz])
    for joint in model.robot.joints:
        assert joint.origin[:3, 3] == pytest.approx([-0.3, 0.0, 0.0])
        assert joint.limit.upper == pytest.approx(math.radians(30.0), abs=1e-11)
        assert joint.limit.effort == pytest.approx(UnitSpec.effort)
    body = _load(bullet, text, tmp_path)
    assert bullet.getJointInfo(body, 1)[8:10] == pytest.approx(
        (-math.radians(30), math.radians(30)), abs=1e-10
    )
    assert bullet.getDynamicsInfo(body, 0)[0] == pytest.approx(1.25)
    # None keeps the file's value.
    assert load_spec(radius=None) == UnitSpec.from_urdf()


def test_unit_file_values_flow_into_the_spec(unit_variant):
    path = unit_variant(lambda t: t.replace('<mass value="0.5"/>', '<mass value="0.7"/>'))
    assert UnitSpec.from_urdf(path).mass == pytest.approx(0.7)


# -- validation --------------------------------------------------------------------------
@pytest.mark.parametrize("units", [0, -3, 1.5, "3", True, None])
def test_bad_unit_count_is_a_config_error(unit_spec: UnitSpec, units: object):
    with pytest.raises(ConfigError, match="units"):
        validate_units(units)
    with pytest.raises(ConfigError, match="units"):
        urdf_text(unit_spec, units)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"radius": -0.01}, "radius"),
        ({"radius": 0.0}, "radius"),
        ({"radius": 0.1}, "radius"),  # == link_length / 2
        ({"link_length": 0.05}, "radius"),  # now radius 0.03 >= 0.025
        ({"link_length": math.nan}, "link_length"),
        ({"mass": 0.0}, "mass"),
        ({"mass": math.inf}, "mass"),
        ({"joint_limit_deg": 0.0}, "joint_limit_deg"),
        ({"joint_limit_deg": -10.0}, "joint_limit_deg"),
        ({"joint_limit_deg": 180.0}, "joint_limit_deg"),
        ({"joint_limit_deg": 270.0}, "joint_limit_deg"),
        ({"rgba": (1.0, 1.0, 1.0)}, "rgba"),
        ({"colour": (1.0, 1.0, 1.0, 1.0)}, "unit parameter"),
    ],
)
def test_bad_parameters_are_config_errors(overrides: dict, field: str):
    with pytest.raises(ConfigError, match=field):
        load_spec(**overrides)


def test_missing_unit_file_is_a_urdf_error(tmp_path: Path):
    with pytest.raises(URDFError, match="does not exist"):
        UnitSpec.from_urdf(tmp_path / "nope.urdf")


@pytest.mark.parametrize(
    "edit",
    [
        pytest.param(lambda t: t[: len(t) // 2], id="truncated"),
        pytest.param(lambda t: "this is not xml", id="not-xml"),
        pytest.param(lambda t: "", id="empty"),
    ],
)
def test_malformed_unit_file_is_a_urdf_error(unit_variant, edit):
    with pytest.raises(URDFError, match="malformed"):
        UnitSpec.from_urdf(unit_variant(edit))


_SECOND_JOINT = """
  <link name="extra_link"/>
  <joint name="extra_joint" type="revolute">
    <parent link="unit_link"/>
    <child link="extra_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.4" upper="0.4" effort="50" velocity="3"/>
  </joint>
</robot>"""


def _without_joint(text: str) -> str:
    start, end = text.index("  <joint"), text.index("</joint>") + len("</joint>")
    return text[:start] + text[end:]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        pytest.param(
            lambda t: t.replace("</robot>", _SECOND_JOINT), "exactly 1 joint, got 2", id="two"
        ),
        pytest.param(_without_joint, "exactly 1 joint, got 0", id="none"),
        pytest.param(
            lambda t: t.replace('type="revolute"', 'type="continuous"'), "revolute", id="type"
        ),
        pytest.param(
            lambda t: t.replace('lower="-0.4363323130"', 'lower="-0.2"'), "symmetric", id="asym"
        ),
        pytest.param(
            lambda t: t.replace('radius="0.03"', 'radius="0.15"'), "radius", id="fat-unit"
        ),
    ],
)
def test_inconsistent_unit_file_is_a_urdf_error(unit_variant, edit, message: str):
    with pytest.raises(URDFError, match=message):
        UnitSpec.from_urdf(unit_variant(edit))


def test_every_error_is_a_snake_bullet_error():
    assert issubclass(ConfigError, SnakeBulletError)
    assert issubclass(URDFError, SnakeBulletError)
