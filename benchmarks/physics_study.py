"""Convergence study behind the physics defaults (``docs/physics.md``).

Runs the N-unit snake (default N = 9) through the ±25° bouncing propagation gait
(40 steps) and prints Markdown tables:

1. dt / solver convergence: displacement, heading change, residual speed at the
   step ends and joint tracking error, for hz ∈ {120, 240, 480, 960} and
   solver_iterations ∈ {10, 20, 50} (the base count: bodies longer than 9 units add
   ``solver_iterations_per_unit`` per unit, and the tables show the effective count);
2. rotation spread of the body-frame result over initial yaws, coulomb vs native;
3. displacement per step vs friction ratio μ_l/μ_t ∈ {10, 20, 50, 100} at several
   scales of μ_l;
4. the regime of the ``coulomb`` law: how often each axis is at its Coulomb cap;
5. the joint reference: the default cosine move vs the target commanded once per
   step, for each hz (table T);
6. a uniform rescale k of both friction coefficients (table K).

Usage::

    python benchmarks/physics_study.py [--units 9] [--steps 40] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from snake_bullet.rollout import (
    DEFAULT_YAWS,
    body_frame_displacement,
    bouncing_gait,
    heading_spread,
    plan_targets,
)
from snake_bullet.sim.bullet_world import BulletWorld
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.storage import atomic_write_text
from training.cli._types import positive_int, unit_count, writable_file

HZ = (120.0, 240.0, 480.0, 960.0)
ITERATIONS = (10, 20, 50)
RATIOS = (10, 20, 50, 100)
LATERAL_SCALES = (1.0, 5.0, 20.0)
PARTS = ("convergence", "spread", "friction", "regime", "trajectory", "rescale")


def measure(units: int, actions: str, physics: PhysicsConfig) -> dict[str, Any]:
    """One rollout with per-step diagnostics (residual speed, tracking error)."""
    plan = plan_targets(units, actions)
    started = time.perf_counter()
    with BulletWorld(units, physics=physics) as world:
        start = world.head_pose()
        yaw, previous = start[2], start[2]
        residual, tracking, tilt = [], [], 0.0
        for targets in plan:
            world.step(targets)
            residual.append(world.max_link_speed())
            tracking.append(
                max(abs(a - t) for a, t in zip(world.joint_angles_deg(), targets, strict=True))
            )
            tilt = max(tilt, world.max_roll_pitch_deg())
            raw = world.head_pose()[2]
            yaw += math.remainder(raw - previous, 2 * math.pi)
            previous = raw
        end = world.head_pose()
    wall = time.perf_counter() - started
    forward, left = body_frame_displacement(start, end)
    return {
        "hz": physics.hz,
        "solver_iterations": physics.iterations_for(units),
        "mu_tangential": physics.mu_tangential,
        "mu_lateral": physics.mu_lateral,
        "forward_m": forward,
        "left_m": left,
        "distance_m": math.hypot(forward, left),
        "heading_change_deg": math.degrees(yaw - start[2]),
        "residual_max_mps": max(residual),
        "residual_median_mps": statistics.median(residual),
        "tracking_max_deg": max(tracking),
        "tilt_max_deg": tilt,
        "wall_s": wall,
        "substeps_per_s": len(plan) * physics.substeps_per_control / wall,
    }


def _slip_speeds(
    units: int, actions: str, physics: PhysicsConfig
) -> tuple[list[float], list[float]]:
    """|tangential| and |lateral| speed of every link after every substep of a rollout."""
    tangential: list[float] = []
    lateral: list[float] = []
    with BulletWorld(units, physics=physics) as world:
        client, body, joints = world.client, world.body, list(range(units))
        step = world._step  # diagnostic hook around the world's stepSimulation

        def observed_step() -> None:
            step()
            frames = [
                (client.getBasePositionAndOrientation(body)[1], client.getBaseVelocity(body)[0])
            ]
            frames += [
                (s[1], s[6]) for s in client.getLinkStates(body, joints, computeLinkVelocity=1)
            ]
            for (qx, qy, qz, qw), (vx, vy, _) in frames:
                yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
                c, s = math.cos(yaw), math.sin(yaw)
                tangential.append(abs(c * vx + s * vy))
                lateral.append(abs(-s * vx + c * vy))

        world._step = observed_step  # type: ignore[method-assign]
        for targets in plan_targets(units, actions):
            world.step(targets)
    return tangential, lateral


def friction_regime(units: int, actions: str) -> list[dict[str, Any]]:
    """How often each axis of the ``coulomb`` law is at its Coulomb cap.

    Below the cap the force is viscous, ``-m v / coulomb_time_constant``; it saturates
    at ``μ m g`` once the slip speed exceeds ``μ g τ`` (the regularisation speed).
    Slip speeds are read after every substep (the state the next ``apply()`` sees).
    """
    rows = []
    base = PhysicsConfig()
    for mu_l in LATERAL_SCALES:
        physics = replace(base, mu_lateral=mu_l, mu_tangential=mu_l / 100)
        tau, g = physics.coulomb_time_constant, physics.gravity
        v_t, v_n = physics.mu_tangential * g * tau, physics.mu_lateral * g * tau
        tangential, lateral = _slip_speeds(units, actions, physics)
        rows.append(
            {
                "mu_lateral": physics.mu_lateral,
                "mu_tangential": physics.mu_tangential,
                "regularisation_t_mps": v_t,
                "regularisation_n_mps": v_n,
                "saturated_t": sum(v > v_t for v in tangential) / len(tangential),
                "saturated_n": sum(v > v_n for v in lateral) / len(lateral),
                "max_slip_t_mps": max(tangential),
                "max_slip_n_mps": max(lateral),
            }
        )
    print("  regime done", file=sys.stderr, flush=True)
    return rows


def trajectories(units: int, actions: str) -> list[dict[str, Any]]:
    """The joint reference against dt: the default cosine move vs a step command.

    ``step`` sets ``move_duration`` to one substep, so the servo gets the new target at
    the first substep and holds it: the target commanded once per control step.
    """
    rows = []
    for profile in ("cosine", "step"):
        for hz in HZ:
            move = PhysicsConfig().move_duration if profile == "cosine" else 1.0 / hz
            row = measure(units, actions, PhysicsConfig(hz=hz, move_duration=move))
            row["profile"] = profile
            rows.append(row)
            print(f"  trajectory {profile} hz={hz:g} done", file=sys.stderr, flush=True)
    for row in rows:
        finest = max((r for r in rows if r["profile"] == row["profile"]), key=lambda r: r["hz"])
        gap = math.dist((row["forward_m"], row["left_m"]), (finest["forward_m"], finest["left_m"]))
        row["error_vs_finest"] = gap / finest["distance_m"]
    return rows


#: Uniform rescales k of the default (μ_t, μ_l) = (0.2, 20): the ratio stays 100.
RESCALES = (0.05, 0.25, 0.5, 1.0, 2.0, 4.0, 50.0, 100.0)


def rescales(units: int, actions: str) -> list[dict[str, Any]]:
    """A uniform rescale of both coefficients, k·(μ_t, μ_l), at the default rate.

    Below its cap the ``coulomb`` law is the viscous ``-m v / τ``, which no μ enters;
    only the caps ``k μ m g`` scale.  So the motion changes with k while some axis is
    capped, and stops changing (bit for bit) once k is so large that none is.
    """
    rows = []
    base = PhysicsConfig()
    for k in RESCALES:
        physics = replace(
            base, mu_tangential=k * base.mu_tangential, mu_lateral=k * base.mu_lateral
        )
        row = measure(units, actions, physics)
        tangential, lateral = _slip_speeds(units, actions, physics)
        tau, g = physics.coulomb_time_constant, physics.gravity
        row["scale"] = k
        row["per_step_m"] = row["distance_m"] / len(actions)
        row["saturated_t"] = sum(v > physics.mu_tangential * g * tau for v in tangential) / len(
            tangential
        )
        row["saturated_n"] = sum(v > physics.mu_lateral * g * tau for v in lateral) / len(lateral)
        rows.append(row)
        print(f"  rescale k={k:g} done", file=sys.stderr, flush=True)
    return rows


def convergence(units: int, actions: str) -> list[dict[str, Any]]:
    rows = []
    for iterations in ITERATIONS:
        for hz in HZ:
            rows.append(measure(units, actions, PhysicsConfig(hz=hz, solver_iterations=iterations)))
            print(f"  hz={hz:g} it={iterations} done", file=sys.stderr, flush=True)
    reference = min(rows, key=lambda r: (-r["hz"], -r["solver_iterations"]))
    for row in rows:
        gap = math.dist(
            (row["forward_m"], row["left_m"]), (reference["forward_m"], reference["left_m"])
        )
        row["error_vs_reference"] = gap / reference["distance_m"]
    return rows


def spreads(units: int, actions: str) -> list[dict[str, Any]]:
    rows = []
    for friction in ("coulomb", "native"):
        started = time.perf_counter()
        result = heading_spread(
            units, actions, yaws=DEFAULT_YAWS, physics=PhysicsConfig(friction=friction)
        )
        rows.append(
            {
                "friction": friction,
                "yaws": list(result.yaws),
                "distances_m": [math.hypot(*d) for d in result.displacements],
                "heading_changes_deg": [math.degrees(h) for h in result.heading_changes],
                "spread_m": result.spread_m,
                "relative_spread": result.relative_spread,
                "heading_spread_deg": math.degrees(result.heading_spread_rad),
                "wall_s": time.perf_counter() - started,
            }
        )
        print(f"  spread {friction} done", file=sys.stderr, flush=True)
    return rows


def friction_ratios(units: int, actions: str) -> list[dict[str, Any]]:
    rows = []
    base = PhysicsConfig()
    for mu_l in LATERAL_SCALES:
        for ratio in RATIOS:
            physics = replace(base, mu_lateral=mu_l, mu_tangential=mu_l / ratio)
            row = measure(units, actions, physics)
            row["ratio"] = ratio
            row["per_step_m"] = row["distance_m"] / len(actions)
            rows.append(row)
        print(f"  friction mu_l={mu_l:g} done", file=sys.stderr, flush=True)
    return rows


def _table(headers: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def report(results: dict[str, Any]) -> str:
    out = [
        f"N = {results['units']}, {results['steps']} steps of the ±25° bouncing gait, "
        f"default physics otherwise: {results['defaults']}",
        "",
        "### dt and solver convergence (reference: highest hz, most iterations)",
        "",
        _table(
            [
                "iterations",
                "hz",
                "forward m",
                "left m",
                "|d| m",
                "vs ref",
                "heading °",
                "residual max m/s",
                "residual median m/s",
                "tracking max °",
                "wall s",
                "substeps/s",
            ],
            [
                [
                    str(r["solver_iterations"]),
                    f"{r['hz']:g}",
                    f"{r['forward_m']:.4f}",
                    f"{r['left_m']:.4f}",
                    f"{r['distance_m']:.4f}",
                    f"{100 * r['error_vs_reference']:.2f}%",
                    f"{r['heading_change_deg']:.2f}",
                    f"{r['residual_max_mps']:.1e}",
                    f"{r['residual_median_mps']:.1e}",
                    f"{r['tracking_max_deg']:.1e}",
                    f"{r['wall_s']:.2f}",
                    f"{r['substeps_per_s']:.0f}",
                ]
                for r in results["convergence"]
            ],
        ),
        "",
        "### 240 vs 480 Hz, per solver iteration count",
        "",
    ]
    by_key = {(r["hz"], r["solver_iterations"]): r for r in results["convergence"]}
    pair_rows = []
    for iterations in sorted({r["solver_iterations"] for r in results["convergence"]}):
        a, b = by_key.get((240.0, iterations)), by_key.get((480.0, iterations))
        if a and b:
            gap = math.dist((a["forward_m"], a["left_m"]), (b["forward_m"], b["left_m"]))
            pair_rows.append(
                [
                    str(iterations),
                    f"{100 * gap / b['distance_m']:.2f}%",
                    f"{100 * abs(a['distance_m'] - b['distance_m']) / b['distance_m']:.2f}%",
                    f"{abs(a['heading_change_deg'] - b['heading_change_deg']):.2f}",
                ]
            )
    out += [
        _table(
            ["iterations", "|d240 − d480| / |d480|", "||d240|−|d480|| / |d480|", "Δheading °"],
            pair_rows,
        ),
        "",
        "### Rotation spread over initial yaws " + str(list(DEFAULT_YAWS)),
        "",
        _table(
            [
                "friction",
                "|d| per yaw m",
                "heading per yaw °",
                "spread m",
                "spread / mean",
                "heading spread °",
            ],
            [
                [
                    r["friction"],
                    " ".join(f"{d:.3f}" for d in r["distances_m"]),
                    " ".join(f"{h:.1f}" for h in r["heading_changes_deg"]),
                    f"{r['spread_m']:.1e}",
                    f"{100 * r['relative_spread']:.1f}%",
                    f"{r['heading_spread_deg']:.1e}",
                ]
                for r in results["spread"]
            ],
        ),
        "",
        "### Displacement per step vs friction ratio (default hz and iterations)",
        "",
        _table(
            [
                "μ_l",
                "μ_t",
                "μ_l/μ_t",
                "per step m",
                "heading °",
                "residual max m/s",
                "tracking max °",
            ],
            [
                [
                    f"{r['mu_lateral']:g}",
                    f"{r['mu_tangential']:g}",
                    str(r["ratio"]),
                    f"{r['per_step_m']:.4f}",
                    f"{r['heading_change_deg']:.1f}",
                    f"{r['residual_max_mps']:.1e}",
                    f"{r['tracking_max_deg']:.1e}",
                ]
                for r in results["friction"]
            ],
        ),
        "",
        "### Friction regime of the coulomb law at ratio 100 (fraction of link-substeps "
        "at the Coulomb cap)",
        "",
        _table(
            [
                "μ_l",
                "μ_t",
                "cap speed t m/s",
                "cap speed n m/s",
                "at cap t",
                "at cap n",
                "max slip t m/s",
                "max slip n m/s",
            ],
            [
                [
                    f"{r['mu_lateral']:g}",
                    f"{r['mu_tangential']:g}",
                    f"{r['regularisation_t_mps']:.3g}",
                    f"{r['regularisation_n_mps']:.3g}",
                    f"{100 * r['saturated_t']:.1f}%",
                    f"{100 * r['saturated_n']:.1f}%",
                    f"{r['max_slip_t_mps']:.3f}",
                    f"{r['max_slip_n_mps']:.3f}",
                ]
                for r in results["regime"]
            ],
        ),
        "",
        "### The joint reference vs dt (step = the target commanded once per control step)",
        "",
        _table(
            [
                "profile",
                "hz",
                "forward m",
                "left m",
                "|d| m",
                "vs finest hz",
                "heading °",
                "residual max m/s",
                "tracking max °",
            ],
            [
                [
                    r["profile"],
                    f"{r['hz']:g}",
                    f"{r['forward_m']:.4f}",
                    f"{r['left_m']:.4f}",
                    f"{r['distance_m']:.4f}",
                    f"{100 * r['error_vs_finest']:.2f}%",
                    f"{r['heading_change_deg']:.2f}",
                    f"{r['residual_max_mps']:.1e}",
                    f"{r['tracking_max_deg']:.1e}",
                ]
                for r in results["trajectory"]
            ],
        ),
        "",
        "### Uniform rescale k·(μ_t, μ_l) of the defaults (ratio 100 throughout)",
        "",
        _table(
            [
                "k",
                "μ_t",
                "μ_l",
                "per step m",
                "heading °",
                "at cap t",
                "at cap n",
                "residual max m/s",
                "forward m (17 digits)",
            ],
            [
                [
                    f"{r['scale']:g}",
                    f"{r['mu_tangential']:g}",
                    f"{r['mu_lateral']:g}",
                    f"{r['per_step_m']:.4f}",
                    f"{r['heading_change_deg']:.2f}",
                    f"{100 * r['saturated_t']:.1f}%",
                    f"{100 * r['saturated_n']:.1f}%",
                    f"{r['residual_max_mps']:.1e}",
                    f"{r['forward_m']!r}",
                ]
                for r in results["rescale"]
            ],
        ),
        "",
        f"Total wall time: {results['wall_s']:.0f} s",
    ]
    return "\n".join(out)


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, default=9)
    parser.add_argument("--steps", type=positive_int, default=40)
    parser.add_argument(
        "--json", type=writable_file, help="also write the raw results to this JSON file"
    )
    parser.add_argument(
        "--only",
        choices=PARTS,
        action="append",
        help="run only these parts (repeatable)",
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:
    parts = args.only or list(PARTS)
    actions = bouncing_gait(args.steps)
    started = time.perf_counter()
    results: dict[str, Any] = {
        "units": args.units,
        "steps": args.steps,
        "actions": actions,
        "defaults": PhysicsConfig().as_dict(),
        "convergence": convergence(args.units, actions) if "convergence" in parts else [],
        "spread": spreads(args.units, actions) if "spread" in parts else [],
        "friction": friction_ratios(args.units, actions) if "friction" in parts else [],
        "regime": friction_regime(args.units, actions) if "regime" in parts else [],
        "trajectory": trajectories(args.units, actions) if "trajectory" in parts else [],
        "rescale": rescales(args.units, actions) if "rescale" in parts else [],
    }
    results["wall_s"] = time.perf_counter() - started
    print(report(results))
    if args.json:
        atomic_write_text(args.json, json.dumps(results, indent=1) + "\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
