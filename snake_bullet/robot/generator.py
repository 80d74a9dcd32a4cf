"""Parametric snake generator: a head link plus N units, composed with yourdfpy.

:func:`build_robot` is a pure function of ``(UnitSpec, units)``; :func:`urdf_text`
serialises it through yourdfpy's writer and then canonicalises every numeric
attribute to a fixed format, so the text is byte-stable and golden files can be
compared exactly.  Writing to disk is the separate :func:`write_urdf`.

Conventions: ``link_0`` is the head; ``joint_n`` (n = 1..N) connects
``link_{n-1}`` to ``link_n``, so joint 1 is next to the head.  Each link frame
sits at the link's front end with the body along −x, so in the straight shape
the head points to +x of its own frame and the body trails behind it.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, URDFError, expected
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.storage import atomic_write_text

#: Numeric attributes that yourdfpy writes with ``str(float)``.
_NUMERIC_ATTRS = frozenset(
    {
        "xyz",
        "rpy",
        "radius",
        "length",
        "value",
        "ixx",
        "ixy",
        "ixz",
        "iyy",
        "iyz",
        "izz",
        "lower",
        "upper",
        "effort",
        "velocity",
        "rgba",
        "damping",
        "friction",
    }
)
#: Cylinders are along z; roll then yaw by 90° lays them along x without gimbal lock.
_ALONG_X = (math.pi / 2, 0.0, math.pi / 2)


#: Most units a snake may have: every command, config and the env refuse more before any
#: work.  A 1000-unit URDF takes about 3.5 s to generate; the physics steps at most 58 at
#: the default solver rule (``PhysicsConfig.iterations_for``), the cache fills at most
#: N = 17 (``snake_bullet.cache.cost.MAX_FILL_PAIRS``); ``--units 1000000000`` used to build a
#: billion-joint tuple (or URDF) for minutes before anything said no.
MAX_UNITS = 1000


def validate_units(units: object) -> int:
    """Return ``units`` as an int in 1..:data:`MAX_UNITS`, or raise :class:`ConfigError`."""
    if isinstance(units, bool) or not isinstance(units, int | np.integer):
        raise ConfigError(expected("units", "an integer >= 1", units))
    if units < 1:
        raise ConfigError(expected("units", "an integer >= 1", units))
    if units > MAX_UNITS:
        raise ConfigError(expected("units", f"at most {MAX_UNITS}", units))
    return int(units)


def _pose(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    import yourdfpy.urdf as yu  # transformations helper shipped with yourdfpy

    matrix = yu.tra.euler_matrix(*rpy)
    matrix[:3, 3] = xyz
    return np.asarray(matrix, dtype=float)


def _link(spec: UnitSpec, name: str) -> Any:
    import yourdfpy

    centre = (-spec.link_length / 2, 0.0, 0.0)
    ixx, iyy, izz = spec.inertia_diagonal()
    geometry = yourdfpy.Geometry(
        cylinder=yourdfpy.Cylinder(radius=spec.radius, length=spec.link_length)
    )
    return yourdfpy.Link(
        name=name,
        inertial=yourdfpy.Inertial(
            origin=_pose(centre, (0.0, 0.0, 0.0)),
            mass=spec.mass,
            inertia=np.diag([ixx, iyy, izz]),
        ),
        visuals=[
            yourdfpy.Visual(
                name=f"{name}_visual",
                origin=_pose(centre, _ALONG_X),
                geometry=geometry,
                material=yourdfpy.Material(name="head_color" if name == "link_0" else "unit_color"),
            )
        ],
        collisions=[
            yourdfpy.Collision(
                name=f"{name}_collision", origin=_pose(centre, _ALONG_X), geometry=geometry
            )
        ],
    )


def build_robot(spec: UnitSpec, units: int) -> Any:
    """A yourdfpy ``Robot``: head ``link_0`` plus ``units`` copies of the unit."""
    import yourdfpy

    units = validate_units(units)
    head_rgba = np.array([0.9, 0.4, 0.1, 1.0])
    links = [_link(spec, f"link_{i}") for i in range(units + 1)]
    joints = [
        yourdfpy.Joint(
            name=f"joint_{n}",
            type="revolute",
            parent=f"link_{n - 1}",
            child=f"link_{n}",
            origin=_pose((-spec.link_length, 0.0, 0.0), (0.0, 0.0, 0.0)),
            axis=np.array([0.0, 0.0, 1.0]),
            limit=yourdfpy.Limit(
                effort=spec.effort,
                velocity=spec.velocity,
                lower=-spec.joint_limit_rad,
                upper=spec.joint_limit_rad,
            ),
        )
        for n in range(1, units + 1)
    ]
    materials = [
        yourdfpy.Material(name="head_color", color=yourdfpy.Color(rgba=head_rgba)),
        yourdfpy.Material(name="unit_color", color=yourdfpy.Color(rgba=np.array(spec.rgba))),
    ]
    return yourdfpy.Robot(name=f"snake_{units}", links=links, joints=joints, materials=materials)


def _fmt(token: str) -> str:
    value = round(float(token), 12)
    return "0" if value == 0 else f"{value:.12g}"  # also folds -0 into 0


def urdf_text(spec: UnitSpec, units: int) -> str:
    """Byte-stable URDF text of the N-unit snake, validated before it is returned.

    Remembered per (spec, units) (:mod:`snake_bullet.robot.urdf_memo`), so a body built
    before is had without importing yourdfpy.
    """
    from snake_bullet.robot.urdf_memo import remembered

    units = validate_units(units)
    inputs = json.dumps([asdict(spec), units], sort_keys=True).encode()
    text: str = remembered("snake", Path(__file__), inputs, lambda: _generate(spec, units))
    return text


def _generate(spec: UnitSpec, units: int) -> str:
    import yourdfpy
    from lxml import etree

    model = yourdfpy.URDF(
        robot=build_robot(spec, units), build_scene_graph=False, load_meshes=False
    )
    if not model.validate():
        raise URDFError(f"generated URDF failed yourdfpy validation: {model.errors}")
    tree = model.write_xml()
    for element in tree.iter():
        for key, raw in element.attrib.items():
            if key in _NUMERIC_ATTRS:
                element.set(key, " ".join(_fmt(t) for t in raw.split()))
    body = etree.tostring(tree, pretty_print=True, xml_declaration=True, encoding="utf-8")
    return body.decode("utf-8")


def write_urdf(path: str | os.PathLike[str], text: str) -> Path:
    """Write generated URDF text atomically."""
    return atomic_write_text(path, text)


def load_spec(unit_path: str | os.PathLike[str] | None = None, **overrides: Any) -> UnitSpec:
    """The unit from its URDF with optional overrides (``None`` keeps the file's value)."""
    return UnitSpec.from_urdf(unit_path).with_overrides(**overrides)
