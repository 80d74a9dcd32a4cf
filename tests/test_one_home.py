"""One home per concept: each name below is defined at module level in exactly one
module of the package, the one listed.  Importers use that definition; a second
definition (even an equal one) is a second home that can drift."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: concept name -> its one home
HOMES = {
    "Pose": "snake_bullet/poses.py",
    "BACKENDS": "snake_bullet/backends.py",
    "BACKEND_ALIASES": "snake_bullet/backends.py",
    "canonical_backend": "snake_bullet/backends.py",
    # The engine seam: one record per engine, the body and the scene it is handed.
    "ENGINES": "snake_bullet/sim/engines.py",
    "EngineRecord": "snake_bullet/sim/engines.py",
    "Capabilities": "snake_bullet/sim/engines.py",
    "make_world": "snake_bullet/sim/engines.py",
    "Body": "snake_bullet/sim/body.py",
    "Scene": "snake_bullet/sim/scene.py",
    "choose_backend": "snake_bullet/backends.py",
    "CACHE_FRICTION": "snake_bullet/cache/memo.py",
    "CAMERAS": "snake_bullet/render/cameras.py",
    "History": "training/learner/metrics.py",
    "outcome_counts": "training/learner/metrics.py",
    "judge": "training/learner/task.py",
    # The Task seam and the one assembly of graph, encoder, backend and task.
    "Task": "training/learner/task.py",
    "TASKS": "training/learner/task.py",
    "ReachTask": "training/learner/task.py",
    "Episode": "training/learner/assembly.py",
    "assemble": "training/learner/assembly.py",
    "backend_for": "training/learner/assembly.py",
    "make_graph": "training/learner/assembly.py",
    # One home for learners.
    "Learner": "training/learners/base.py",
    "LEARNERS": "training/learners/base.py",
    "make_learner": "training/learners/base.py",
    "WholeBodyLearner": "training/learners/whole_body.py",
    "DesignedGait": "training/learners/gait.py",
    "PPOLearner": "training/learners/ppo.py",
    "EpisodeRecorder": "training/learners/ppo.py",
    "tail_length": "training/learner/metrics.py",
    "success_rate_last": "training/learner/metrics.py",
    "rate_per": "training/learner/metrics.py",
    "history_metrics": "training/learner/metrics.py",
    "OUTCOMES": "training/learner/task.py",
    "bin_index": "training/learner/encoding.py",
    "bin_indices": "training/learner/encoding.py",
    "angle_region_edges": "training/learner/encoding.py",
    "HistoryCodec": "training/learner/encoding.py",
    # The size bounds (docs/reliability.md): one maximum per concept.
    "MAX_UNITS": "snake_bullet/robot/generator.py",
    "MAX_STEPS": "snake_bullet/propagation.py",
    "MAX_TRIALS": "training/learner/config.py",
    "MAX_FRAME_SIDE": "snake_bullet/render/frames.py",
    "RAY_CONNECT_TIMEOUT_S": "snake_bullet/cache/fill_ray.py",
}


def _module_level_names(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def _definitions() -> dict[str, list[str]]:
    found: dict[str, list[str]] = {name: [] for name in HOMES}
    for path in sorted([*ROOT.glob("snake_bullet/**/*.py"), *ROOT.glob("training/**/*.py")]):
        for name in _module_level_names(path) & set(HOMES):
            found[name].append(str(path.relative_to(ROOT)))
    return found


@pytest.mark.parametrize("name", sorted(HOMES))
def test_each_concept_is_defined_once_in_its_home(name: str) -> None:
    """Mutation tried: ``Pose = tuple[float, float, float]`` back in
    ``snake_bullet/sim/bullet_world.py`` (its old second home) fails ``Pose``;
    ``BACKENDS`` redefined in ``snake_bullet/sim/engines.py`` fails ``BACKENDS``;
    ``MAX_UNITS = 1000`` back in ``training/study/markov/spaces.py`` (its old second home) fails
    ``MAX_UNITS``."""
    assert _definitions()[name] == [HOMES[name]]


def test_importers_share_the_one_definition() -> None:
    import snake_bullet.poses
    import snake_bullet.sim.bullet_world
    import training.learner.config
    from snake_bullet import backends

    assert snake_bullet.sim.bullet_world.Pose is snake_bullet.poses.Pose
    assert training.learner.config.canonical_backend is backends.canonical_backend


#: The task's reward rules, read only by their home, the config that validates them, and
#: the trainer's fast path (inlined, or compiled in ``training/learner/kernel.py``), which
#: ``tests/test_trainer.py`` replays through :class:`training.learner.task.ReachTask`.
RULES = {"direction_limit_deg", "reward_goal", "penalty_direction", "penalty_joint"}
RULE_READERS = {
    "training/learner/task.py",
    "training/learner/config.py",
    "training/learner/trainer.py",
}
RULE_READERS |= {"training/learner/kernel.py"}
# The task family's own rules (waypoints reuse the paper's penalties), and the vector env's
# copy of them for its compiled step, checked bit for bit against the tasks.
RULE_READERS |= {"training/learner/family.py", "training/envs/vector.py"}


def test_only_the_task_reads_the_reward_rules() -> None:
    """Mutation tried: the whole-body learner judging its moves inline again
    (``if abs(direction) > task.direction_limit_deg: ...`` in ``training/learners/whole_body.py``,
    the third copy this replaced) fails here."""
    readers = set()
    for path in sorted(ROOT.glob("training/**/*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in RULES:
                readers.add(str(path.relative_to(ROOT)))
    assert readers <= RULE_READERS
    assert "training/learner/task.py" in readers


# -- the Markov check bins and codes observations as the learner's encoder does ----------
@pytest.mark.parametrize(("units", "past"), [(2, 1), (3, 2), (4, 3), (5, 2), (3, 0)])
def test_the_markov_check_observes_what_the_encoder_encodes(units: int, past: int) -> None:
    """Counting by the learner's own :class:`StateEncoder` (its angle edges, its history
    code) over every reachable (state, history) gives the check's counts for the paper's
    10° regions.  Mutation tried: ``angle_region_edges`` without the closed last region
    (25° alone in an extra region) changes the observation count here."""
    from collections import Counter

    from snake_bullet.propagation import ShapeGraph
    from training.learner.config import EncodingConfig
    from training.learner.encoding import StateEncoder
    from training.study.markov.check import ACTIONS, LIMIT_DEG, _reach, markov_details

    encoder = StateEncoder(EncodingConfig(past=past), len(ACTIONS))
    graph = ShapeGraph((0,) * units, ACTIONS, LIMIT_DEG)
    per_obs: Counter[int] = Counter()
    for s, k, v in _reach(graph, [graph.root], past):
        head = graph.states[s].angles[0]
        per_obs[encoder.index(1.0, 0.0, head, encoder.history.code(k, v))] += 1
    details = markov_details(units, past, angle_bin_deg=10)
    assert details["observations"] == len(per_obs)
    assert details["aliased_observations"] == sum(c > 1 for c in per_obs.values())
    assert details["state_history_pairs"] == sum(per_obs.values())


def test_the_markov_check_decodes_with_the_codec() -> None:
    """``enumerate_histories`` lists each history newest first (the codec's ``recent``):
    the propagation register holds the same head changes, newest first.  Mutation
    tried: ``_decode`` returning the digits oldest first fails on the first history
    whose last two actions differ."""
    from training.study.markov.check import ACTIONS, enumerate_histories

    units = 4
    for state, recent in enumerate_histories(units, 3):
        m = min(len(recent), units - 1)
        assert state.pending[:m] == tuple(ACTIONS[a] for a in recent[:m])


def test_the_markov_check_derives_its_task_from_the_config() -> None:
    """``ACTIONS`` and ``LIMIT_DEG`` are the paper task's, read from ``TaskConfig``.
    Mutation tried: ``ACTIONS = (-5, 5)`` written out again fails the AST check."""
    from training.learner.config import TaskConfig
    from training.study.markov import check as markov

    assert TaskConfig().actions_deg == markov.ACTIONS
    assert TaskConfig().joint_limit_deg == markov.LIMIT_DEG
    tree = ast.parse(Path(markov.__file__).read_text(encoding="utf-8"))
    values = {
        node.target.id: node.value
        for node in tree.body
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
    }
    for name in ("ACTIONS", "LIMIT_DEG"):
        assert isinstance(values[name], ast.Attribute), f"{name} restates a value"
