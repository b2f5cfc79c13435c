"""One episode runner, three ways to run it: in this process, in spawned worker processes, on a local
Ray instance. The same specs give the same per-episode outcomes every way, in spec order."""

from __future__ import annotations

import pytest

from console.evaluate import EvaluationSetup, record_of, run_specs
from console.sim.evaluate import EpisodeSpec, conditions_grid, specs_grid
from console.sim.scene import SceneCondition


def outcomes(results):
    return [record_of(r) for r in results]


@pytest.fixture(scope="module")
def expert_specs():
    # different feet, angles and backgrounds, two seeds each: some differ in timing or outcome
    conds = conditions_grid([19.0, 26.5], [30.0, 50.0], ["known", "unknown_3"])
    return specs_grid(conds, 2, seed=5)[::2] + [EpisodeSpec(SceneCondition(23.0, 40.0), 11, "P07", "known")]


@pytest.fixture(scope="module")
def expert_in_process(expert_specs, robot_model):
    from console.evaluate import EpisodeRunner

    setup = EvaluationSetup("expert")
    return run_specs(setup, expert_specs, 1, show_progress=False, runner=EpisodeRunner(setup, robot_model))


def test_worker_processes_give_the_same_episodes_in_order(expert_specs, expert_in_process):
    parallel = run_specs(EvaluationSetup("expert"), expert_specs, 2, show_progress=False)
    assert [(r.condition, r.seed) for r in parallel] == [(s.condition, s.seed) for s in expert_specs]
    assert outcomes(parallel) == outcomes(expert_in_process)
    assert parallel[-1].participant_id == "P07" and parallel[-1].background_group == "known"
    assert any(r.judge.dress_success for r in parallel)
    assert len({r.ticks_to_dress for r in parallel}) > 1  # real episodes, not one copied


def test_policy_episodes_match_across_processes():
    """The shipped policy with images and perception: short episodes, one per process."""
    specs = [EpisodeSpec(SceneCondition(19.0, a), k) for k, a in enumerate((30.0, 50.0))]
    setup = EvaluationSetup("shipped", "oracle", ticks=60)
    one = run_specs(setup, specs, 1, show_progress=False)
    two = run_specs(setup, specs, 2, show_progress=False)
    assert outcomes(one) == outcomes(two)
    assert [r.judge.ticks for r in two] == [60, 60]
    # where the policy moved the sock's opening: the same floats, bit for bit, and not a constant
    progress = [[r.judge.final_progress_m for r in run] for run in (one, two)]
    assert progress[0] == progress[1] and progress[0][0] != progress[0][1]


def test_ray_local_gives_the_same_episodes(expert_specs, expert_in_process):
    import ray  # the cluster extra: `make test` installs it
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = run_specs(EvaluationSetup("expert"), expert_specs, 2, ray_address="local", show_progress=False)
    finally:
        ray.shutdown()
    assert outcomes(on_ray) == outcomes(expert_in_process)


def test_zero_workers_is_a_user_error(expert_specs):
    from console.errors import UserError

    with pytest.raises(UserError, match="--workers"):
        run_specs(EvaluationSetup("expert"), expert_specs, 0)
