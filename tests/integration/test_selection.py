"""``dressing-console train --select-by-rollouts N``: candidates, closed-loop rollouts, the rule, the tables."""

from __future__ import annotations

import json

import pytest
import torch

from console.cli import main
from console.demos import write_demos
from console.policy.checkpoint import load_checkpoint
from console.policy.train import candidates_dir
from console.selection import VALIDATION_SEED, CandidateResult, choose, rank_key, validation_specs

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sel") / "demos"
    write_demos(folder, 3, image_width=64, ticks=12, masks="builtin", progress=None)
    return folder


def result(epoch, loss, dressed, inserted, trials=3):
    return CandidateResult(f"epoch_{epoch:05d}.pt", epoch, loss, trials, dressed, inserted)


def test_the_rule_dress_rate_then_insert_rate_then_lower_loss_then_later_epoch():
    low_loss = result(1, 0.001, 0, 3)
    assert choose([low_loss, result(2, 0.009, 1, 1)]).epoch == 2  # dressing beats loss and inserts
    assert choose([result(1, 0.001, 1, 1), result(2, 0.009, 1, 2)]).epoch == 2  # then inserts
    assert choose([result(1, 0.002, 1, 2), result(2, 0.009, 1, 2)]).epoch == 1  # then the lower loss
    assert choose([result(1, 0.002, 0, 0), result(2, 0.002, 0, 0)]).epoch == 2  # then the later epoch


def test_validation_seeds_are_the_training_conditions_from_10000():
    specs = validation_specs(2)
    assert {s.seed for s in specs} == {VALIDATION_SEED, VALIDATION_SEED + 1}
    assert {(s.condition.foot_length_cm, s.condition.foot_angle_deg, s.condition.background) for s in specs} == {
        (19.0, 30.0, "known"), (19.0, 40.0, "known"), (19.0, 50.0, "known")}


def test_selection_rolls_out_every_candidate_and_keeps_the_one_the_rule_picks(demos, tmp_path, capsys):
    out = tmp_path / "models" / "p.pt"
    rc = main(["train", "--demos", str(demos), "--out", str(out), "--preset", "tiny", "--epochs", "3",
               "--candidate-every", "1", "--select-by-rollouts", "1", "--select-ticks", "12"])
    assert rc == 0
    assert "selected epoch" in capsys.readouterr().out
    record = json.loads((tmp_path / "models" / "p.pt.selection.json").read_text())
    table = (tmp_path / "models" / "p.pt.selection.md").read_text()
    names = sorted(p.name for p in candidates_dir(out).glob("*.pt"))
    assert names == ["epoch_00001.pt", "epoch_00002.pt", "epoch_00003.pt"]
    assert [c["path"] for c in record["candidates"]] == names
    assert record["segmenter"] == "builtin" and record["validation"]["seeds"] == [VALIDATION_SEED, VALIDATION_SEED]
    for c in record["candidates"]:
        assert c["trials"] == 3 and sum(c["failures"].values()) == 3 and c["path"] in table
        ck = load_checkpoint(candidates_dir(out) / c["path"])
        assert ck.train_summary["epoch"] == c["epoch"] and ck.train_summary["held_out_loss"] == c["held_out_loss"]
    # the winner is what the rule picks from the candidates' own rollout results
    rows = [CandidateResult(c["path"], c["epoch"], c["held_out_loss"], c["trials"], c["dressed"], c["inserted"])
            for c in record["candidates"]]
    assert record["chosen"] == choose(rows).path
    assert sorted(rows, key=rank_key)[-1].path == record["chosen"]
    chosen = load_checkpoint(out)
    assert {c["mask_source"] for c in chosen.data_summary["conditions"]} == {"builtin"}  # what it trained on
    assert chosen.train_summary["selection"]["chosen"] == record["chosen"]
    assert chosen.train_summary["epoch"] == record["chosen_epoch"]
    source = load_checkpoint(candidates_dir(out) / record["chosen"]).state_dict
    assert all(torch.equal(source[k], v) for k, v in chosen.state_dict.items())
    assert f"| {record['chosen']} |" in table and "**yes**" in table
    # the rollouts' builtin segmenter clicks each object once it is in view (the sock enters after tick 0);
    # the expert moves the arms here so that the sock surely comes into view
    from console.evaluate import EpisodeRunner, EvaluationSetup
    from console.sim.evaluate import observe
    from console.sim.expert import ScriptedExpert

    runner = EpisodeRunner(EvaluationSetup(str(out), "builtin", 20))
    spec = validation_specs(1)[0]
    step = runner.world.reset(spec.condition, spec.seed)
    runner.controller.reset(spec.condition, spec.seed)
    expert = ScriptedExpert(runner.model, spec.condition, spec.seed)
    clicked = []
    for _ in range(20):
        runner.controller.act(observe(runner.world, step, 128))
        clicked.append(runner.controller.pipeline.prompts.missing())
        step = runner.world.step(expert.act(step))
    assert clicked[0] == ("sock",) and clicked[-1] == ()


def test_a_fine_tune_with_candidate_init_rolls_out_its_input_as_epoch_0(demos, tmp_path):
    first = tmp_path / "first.pt"
    assert main(["train", "--demos", str(demos), "--out", str(first), "--preset", "tiny", "--epochs", "1"]) == 0
    out = tmp_path / "round.pt"
    assert main(["train", "--demos", str(demos), "--out", str(out), "--preset", "tiny", "--epochs", "2",
                 "--init", str(first), "--candidate-init", "--candidate-every", "1",
                 "--select-by-rollouts", "1", "--select-ticks", "12"]) == 0
    record = json.loads((tmp_path / "round.pt.selection.json").read_text())
    assert [c["path"] for c in record["candidates"]] == ["epoch_00000.pt", "epoch_00001.pt", "epoch_00002.pt"]
    start, given = load_checkpoint(candidates_dir(out) / "epoch_00000.pt"), load_checkpoint(first)
    assert all(torch.equal(given.state_dict[k], v) for k, v in start.state_dict.items())  # the input itself
    assert start.normalizer.to_dict() == given.normalizer.to_dict()
    assert start.train_summary["epoch"] == 0 and start.train_summary["init"] == str(first)
    zero = record["candidates"][0]
    assert zero["trials"] == 3 and zero["held_out_loss"] == start.train_summary["held_out_loss"] > 0
    rows = [CandidateResult(c["path"], c["epoch"], c["held_out_loss"], c["trials"], c["dressed"], c["inserted"])
            for c in record["candidates"]]
    assert record["chosen"] == choose(rows).path  # the input competes under the same rule


@pytest.mark.parametrize("flags,words", [
    (["--candidate-init"], "--candidate-init needs --init"),
    (["--select-by-rollouts", "0", "--candidate-every", "1"], "--select-by-rollouts must be at least 1"),
    (["--select-by-rollouts", "1"], "needs candidates"),
    (["--select-by-rollouts", "1", "--candidate-every", "1", "--select-ticks", "0"], "--select-ticks"),
    (["--select-by-rollouts", "1", "--candidate-every", "1", "--workers", "0"], "--workers"),
    (["--candidate-every", "-1"], "--candidate-every"),
])
def test_bad_selection_flags_are_one_line_before_any_training(demos, tmp_path, capsys, flags, words):
    out = tmp_path / "p.pt"
    rc = main(["train", "--demos", str(demos), "--out", str(out), "--preset", "tiny", "--epochs", "3", *flags])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and words in err and len(err.splitlines()) == 1
    assert not out.exists() and not candidates_dir(out).exists()
