"""``snake-bullet generate`` and ``snake-bullet rollout``, called in-process.

``capfd`` (not ``capsys``) captures the file descriptors, so output that PyBullet's C
code writes straight to fd 1 would show up here and break the JSON checks.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from snake_bullet.robot.generator import load_spec, urdf_text
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from training.cli import main


def run_cli(capfd: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    out, err = capfd.readouterr()
    return code, out, err


def assert_one_line_error(code: int, out: str, err: str) -> None:
    assert code == 2
    assert out == ""
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert "error" in err


# -- generate ----------------------------------------------------------------------------
def test_generate_to_stdout(capfd):
    code, out, err = run_cli(capfd, "generate", "--units", "3")
    assert (code, err) == (0, "")
    assert out == urdf_text(UnitSpec.from_urdf(), 3)


def test_generate_to_file_with_overrides(capfd, tmp_path: Path):
    target = tmp_path / "out" / "snake.urdf"
    code, out, err = run_cli(
        capfd,
        "generate",
        "--units",
        "2",
        "--out",
        str(target),
        "--link-length",
        "0.3",
        "--radius",
        "0.04",
        "--mass",
        "0.8",
        "--joint-limit",
        "30",
    )
    assert (code, err) == (0, "")
    assert str(target) in out
    expected = urdf_text(load_spec(link_length=0.3, radius=0.04, mass=0.8, joint_limit_deg=30), 2)
    assert target.read_text(encoding="utf-8") == expected
    assert 'length="0.3"' in expected and 'upper="0.523598775598"' in expected


def test_generate_from_a_custom_unit_file(capfd, unit_variant):
    unit = unit_variant(lambda t: t.replace('<mass value="0.5"/>', '<mass value="0.7"/>'))
    code, out, _ = run_cli(capfd, "generate", "--units", "1", "--unit", str(unit))
    assert code == 0
    assert out.count('<mass value="0.7"/>') == 2


_TWO_JOINTS = """<link name="x"/><joint name="j2" type="revolute"><parent link="unit_link"/>
<child link="x"/><axis xyz="0 0 1"/><limit lower="-0.4" upper="0.4" effort="1" velocity="1"/>
</joint></robot>"""


def _no_joint(text: str) -> str:
    return text[: text.index("  <joint")] + text[text.index("</joint>") + len("</joint>") :]


@pytest.mark.parametrize(
    "argv",
    [
        pytest.param([], id="no-units"),
        pytest.param(["--units", "0"], id="zero"),
        pytest.param(["--units", "-2"], id="negative"),
        pytest.param(["--units", "2.5"], id="non-int"),
        pytest.param(["--units", "many"], id="word"),
        pytest.param(["--units", "2", "--radius", "-0.01"], id="negative-radius"),
        pytest.param(["--units", "2", "--radius", "0.1"], id="radius-half-link"),
        pytest.param(["--units", "2", "--link-length", "0.05"], id="short-link"),
        pytest.param(["--units", "2", "--mass", "0"], id="zero-mass"),
        pytest.param(["--units", "2", "--joint-limit", "0"], id="limit-0"),
        pytest.param(["--units", "2", "--joint-limit", "-5"], id="limit-negative"),
        pytest.param(["--units", "2", "--joint-limit", "180"], id="limit-180"),
        pytest.param(["--units", "2", "--joint-limit", "nan"], id="limit-nan"),
        pytest.param(["--units", "2", "--unit", "/no/such/unit.urdf"], id="missing-unit"),
    ],
)
def test_generate_bad_input_is_one_line_exit_2(capfd, argv: list[str]):
    assert_one_line_error(*run_cli(capfd, "generate", *argv))


@pytest.mark.parametrize(
    "edit",
    [
        pytest.param(lambda t: t[:200], id="malformed"),
        pytest.param(lambda t: t.replace("</robot>", _TWO_JOINTS), id="two-joints"),
        pytest.param(_no_joint, id="no-joint"),
    ],
)
def test_generate_bad_unit_file_is_one_line_exit_2(capfd, unit_variant, edit):
    unit = unit_variant(edit)
    code, out, err = run_cli(capfd, "generate", "--units", "2", "--unit", str(unit))
    assert_one_line_error(code, out, err)
    assert str(unit) in err


def test_generate_unwritable_out_is_one_line_exit_2(capfd, tmp_path: Path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    code, out, err = run_cli(capfd, "generate", "--units", "1", "--out", str(blocker / "x.urdf"))
    assert_one_line_error(code, out, err)
    assert not (blocker / "x.urdf").exists()


# -- rollout -----------------------------------------------------------------------------
def test_rollout_json_contract(capfd):
    code, out, err = run_cli(
        capfd, "rollout", "--units", "4", "--actions", "++-+", "--yaw", "0.5", "--x", "1", "--json"
    )
    assert code == 0, err
    payload = json.loads(out)  # the whole of stdout is one JSON object
    assert out.count("\n") == 1
    assert set(payload) >= {"units", "actions", "steps", "friction", "hz", "head", "joints"}
    assert (payload["units"], payload["actions"], payload["steps"]) == (4, "++-+", 4)
    assert len(payload["head"]) == len(payload["joints"]) == payload["steps"] + 1
    assert all(len(row) == 3 for row in payload["head"])
    assert all(len(row) == 4 for row in payload["joints"])
    assert payload["head"][0] == pytest.approx([1.0, 0.0, 0.5], abs=1e-6)
    # joint angles are degrees: after "++" joint 1 is at +10°, after "++-+" at +10° again
    assert payload["joints"][2][0] == pytest.approx(10.0, abs=0.1)
    assert payload["joints"][4][:2] == pytest.approx([10.0, 5.0], abs=0.1)


def test_rollout_json_options_are_used(capfd):
    code, out, _ = run_cli(
        capfd, "rollout", "--units", "2", "--actions", "+", "--friction", "native", "--hz", "480",
        "--json",
    )  # fmt: skip
    assert code == 0
    payload = json.loads(out)
    assert (payload["friction"], payload["hz"]) == ("native", 480.0)


def test_rollout_human_summary(capfd):
    code, out, err = run_cli(capfd, "rollout", "--units", "3", "--actions", "+++--")
    assert code == 0, err
    text = out.lower()
    for word in ("5 steps", "start head pose", "end head pose", "distance", "heading change"):
        assert word in text
    assert len(out.splitlines()) <= 8


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        pytest.param(["--units", "3", "--actions", "+x-"], "'+' and '-'", id="bad-char"),
        pytest.param(["--units", "3", "--actions", "+ +"], "'+' and '-'", id="space"),
        pytest.param(["--units", "3", "--actions", "12"], "'+' and '-'", id="digits"),
        pytest.param(
            ["--units", "3", "--actions", "++++++"], "action 6 ('+') would take joint 1 to 30°",
            id="limit",
        ),
        pytest.param(["--units", "0", "--actions", "+"], "units", id="units"),
        pytest.param(["--units", "3"], "--actions", id="no-actions"),
        pytest.param(["--units", "3", "--actions", "+", "--hz", "0"], "hz", id="hz"),
        pytest.param(["--units", "3", "--actions", "+", "--yaw", "nan"], "yaw", id="nan-yaw"),
        pytest.param(["--units", "3", "--actions", "+", "--friction", "ice"], "friction", id="fr"),
    ],
)  # fmt: skip
def test_rollout_bad_input_is_one_line_exit_2(capfd, argv: list[str], message: str):
    code, out, err = run_cli(capfd, "rollout", *argv)
    assert_one_line_error(code, out, err)
    assert message in err


def test_rollout_limit_error_names_the_limit(capfd):
    # A string that starts with '-' needs the '=' form, or argparse takes it for an option.
    _, _, err = run_cli(capfd, "rollout", "--units", "2", "--actions=-----+------")
    assert err.endswith("action 8 ('-') would take joint 1 to -30°, beyond the ±25° limit\n")


# -- cache info --------------------------------------------------------------------------
def test_cache_info_reports_the_file_and_its_fill(capfd, tmp_path: Path):
    """``cache info`` names the file the config resolves to and counts its entries
    against the reachable primitives: none before ``cache fill``, all after, and it
    writes nothing. Mutation tried: printing ``len(pairs)`` as the entry count fails
    the first check."""
    from snake_bullet.cache.memo import PrimitiveCache
    from snake_bullet.cache.primitive import canonical_pairs
    from snake_bullet.propagation import reachable_pairs
    from training.learner.assembly import make_graph
    from training.learner.config import load_config

    cache_dir = tmp_path / "cache"
    config = load_config(**{"robot.units": 2})
    path = PrimitiveCache(Body(config.robot.spec, 2, config.physics), cache_dir, notify=print).path
    pairs = reachable_pairs(make_graph(config))
    reachable, couples = len(pairs), len(canonical_pairs(pairs))
    argv = ("cache", "info", "--units", "2", "--cache-dir", str(cache_dir))

    code, out, err = run_cli(capfd, *argv)
    assert (code, err) == (0, "")
    assert out == (
        f"cache file: {path}\nentries: 0 of {couples} reachable mirror couples ({reachable} "
        f"pairs)\nmax residual speed: {0.0:.2e} m/s; worst coast drift {0.0:.2e} m, turn "
        f"{0.0:.2e} rad\n"
    )
    assert not cache_dir.exists()

    assert run_cli(capfd, "cache", "fill", *argv[2:], "--jobs", "1")[0] == 0
    filled = PrimitiveCache(Body(config.robot.spec, 2, config.physics), cache_dir)
    code, out, err = run_cli(capfd, *argv)
    assert (code, err) == (0, "")
    drift, turn = filled.worst_drift()
    assert out == (
        f"cache file: {path}\nentries: {couples} of {couples} reachable mirror couples "
        f"({reachable} pairs)\nmax residual speed: {filled.max_residual():.2e} m/s; worst "
        f"coast drift {drift:.2e} m, turn {turn:.2e} rad\n"
    )
    assert 2 * couples == reachable and len(filled) == couples
    assert 0 < drift <= filled.validity.max_drift and 0 < turn <= filled.validity.max_turn
