"""The basic modular unit: geometry, mass and joint limits, read from ``urdf/unit.urdf``.

The URDF file is the single source of the unit's defaults; :class:`UnitSpec`
is what the rest of the package consumes, so overrides (API, CLI, TOML) are a
``dataclasses.replace`` away and are validated in one place.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from snake_bullet.errors import ConfigError, URDFError, expected

#: The repository's unit file; installed copies fall back to the package's data folder.
_REPO_UNIT = Path(__file__).resolve().parents[2] / "urdf" / "unit.urdf"
_PACKAGE_UNIT = Path(__file__).resolve().parents[1] / "data" / "unit.urdf"


def default_unit_path() -> Path:
    return _REPO_UNIT if _REPO_UNIT.is_file() else _PACKAGE_UNIT


@dataclass(frozen=True)
class UnitSpec:
    """One snake unit: a cylindrical link behind one revolute yaw joint."""

    #: Body length along the snake axis (m); also the joint spacing.
    link_length: float = 0.2
    #: Cylinder radius (m); every link rests on the ground at this height.
    radius: float = 0.03
    #: Link mass (kg).
    mass: float = 0.5
    #: Symmetric joint limit (degrees), the paper's ±25°.
    joint_limit_deg: float = 25.0
    #: Motor effort limit (N·m).
    effort: float = 50.0
    #: Joint velocity limit (rad/s).
    velocity: float = 3.0
    #: Visual colour (RGBA).
    rgba: tuple[float, float, float, float] = (0.2, 0.5, 0.8, 1.0)

    def __post_init__(self) -> None:
        for name in ("link_length", "radius", "mass", "joint_limit_deg", "effort", "velocity"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(expected(name, "a number", value))
            if not math.isfinite(value) or value <= 0:
                raise ConfigError(expected(name, "a finite number > 0", value))
        if self.radius >= self.link_length / 2:
            raise ConfigError(
                expected("radius", f"< link_length/2 = {self.link_length / 2:g} m", self.radius)
            )
        if self.joint_limit_deg >= 180:
            raise ConfigError(
                expected("joint_limit_deg", "a value in (0, 180) degrees", self.joint_limit_deg)
            )
        if (
            not isinstance(self.rgba, tuple | list)
            or len(self.rgba) != 4
            or not all(
                isinstance(c, int | float) and not isinstance(c, bool) and 0 <= c <= 1
                for c in self.rgba
            )
        ):
            raise ConfigError(expected("rgba", "four values in [0, 1]", self.rgba))

    @property
    def joint_limit_rad(self) -> float:
        return math.radians(self.joint_limit_deg)

    def inertia_diagonal(self) -> tuple[float, float, float]:
        """Solid cylinder about its own axis (x) and the two transverse axes."""
        axial = self.mass * self.radius**2 / 2
        transverse = self.mass * (3 * self.radius**2 + self.link_length**2) / 12
        return axial, transverse, transverse

    def with_overrides(self, **overrides: Any) -> UnitSpec:
        """Copy with some fields replaced; ``None`` values mean 'keep'."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ConfigError(expected("unit parameter", f"one of {sorted(known)}", unknown[0]))
        return replace(self, **{k: v for k, v in overrides.items() if v is not None})

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str] | None = None) -> UnitSpec:
        """Read the unit from a URDF with exactly one joint and one bodied link.

        The result is remembered per file content (:mod:`snake_bullet.robot.urdf_memo`), so a
        known file is read without importing yourdfpy.
        """
        from snake_bullet.robot.urdf_memo import remembered

        source = Path(path) if path is not None else default_unit_path()
        if not source.is_file():
            raise URDFError(f"unit URDF {str(source)!r} does not exist")
        try:
            content = source.read_bytes()
        except OSError as exc:
            raise URDFError(f"unit URDF {str(source)!r} cannot be read: {exc.strerror}") from None
        found = remembered("unit", Path(__file__), content, lambda: asdict(cls._parse(source)))
        return cls(**{**found, "rgba": tuple(found["rgba"])})

    @classmethod
    def _parse(cls, source: Path) -> UnitSpec:
        from lxml import etree

        try:  # strict XML first: yourdfpy would log the syntax error and parse in recovery mode
            root = etree.parse(str(source), etree.XMLParser(remove_blank_text=True)).getroot()
        except etree.XMLSyntaxError as exc:
            raise URDFError(f"unit URDF {str(source)!r} is not valid XML: {exc}") from None
        if root.tag != "robot":
            raise URDFError(
                f"unit URDF {str(source)!r}: expected a <robot> root element, got <{root.tag}>"
            )
        joints = root.findall("joint")  # the commonest mistake, found without yourdfpy
        if len(joints) != 1:
            raise URDFError(
                f"unit URDF {str(source)!r}: expected exactly 1 joint, got {len(joints)}"
            )
        import yourdfpy  # only now: it pulls in trimesh and scipy, about 1 CPU-s

        try:
            model = yourdfpy.URDF.load(str(source), load_meshes=False, build_scene_graph=False)
        except Exception as exc:  # yourdfpy raises lxml, KeyError, ValueError...
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if isinstance(exc, KeyError):
                first = f"missing attribute {first}"
            raise URDFError(f"unit URDF {str(source)!r} is malformed: {first}") from None
        return cls._from_robot(model.robot, source)

    @classmethod
    def _from_robot(cls, robot: Any, source: Path) -> UnitSpec:
        (joint,) = robot.joints  # exactly one: checked on the XML in _parse
        if joint.type != "revolute" or joint.limit is None:
            raise URDFError(
                f"unit URDF {str(source)!r}: expected a revolute joint with a <limit>, "
                f"got type {joint.type!r}"
            )
        links = {link.name: link for link in robot.links}
        body = links.get(joint.child)
        if body is None or not body.collisions or body.collisions[0].geometry.cylinder is None:
            raise URDFError(
                f"unit URDF {str(source)!r}: expected the joint's child link to carry a "
                "cylinder collision geometry"
            )
        if body.inertial is None or body.inertial.mass is None:
            raise URDFError(f"unit URDF {str(source)!r}: expected the unit link to have a mass")
        cylinder = body.collisions[0].geometry.cylinder
        lower, upper = joint.limit.lower, joint.limit.upper
        if lower is None or upper is None or not math.isclose(-lower, upper, rel_tol=1e-9):
            raise URDFError(
                f"unit URDF {str(source)!r}: expected a symmetric joint limit, "
                f"got [{lower}, {upper}]"
            )
        named = {m.name: m for m in robot.materials}
        rgba: tuple[float, ...] = cls.rgba
        for visual in body.visuals:
            material = visual.material
            if material is not None and material.color is None:
                material = named.get(material.name)
            if material is not None and material.color is not None:
                rgba = tuple(float(c) for c in material.color.rgba)
        try:
            return cls(
                link_length=float(cylinder.length),
                radius=float(cylinder.radius),
                mass=float(body.inertial.mass),
                joint_limit_deg=round(math.degrees(float(upper)), 9),
                effort=float(joint.limit.effort) if joint.limit.effort else cls.effort,
                velocity=float(joint.limit.velocity) if joint.limit.velocity else cls.velocity,
                rgba=rgba,  # type: ignore[arg-type]  # length checked in __post_init__
            )
        except ConfigError as exc:
            raise URDFError(f"unit URDF {str(source)!r}: {exc}") from None
