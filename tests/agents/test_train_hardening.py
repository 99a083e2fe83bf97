"""Training runs survive kill -9 and refuse what would mix two runs or ignore an option.

Kill tests run ``nanonav train`` in a subprocess with a tiny network and step budget, kill it
(``SIGKILL`` at a random moment, or injected between the replay and the checkpoint writes
with ``NANONAV_FAULT``), ``--resume`` it, and check that the log holds each episode once and
that the checkpoint, the replay buffer and the log agree.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from test_agent_train import TINY as TRAIN_TINY

from nanonav.agents.checkpoints import Checkpoint, CheckpointError, load_checkpoint, save_checkpoint
from nanonav.agents.train import Budget, TrainConfig, config_from_preset, train
from nanonav.cli import main
from nanonav.world.files import FolderLock

#: The training tests' tiny agent, checkpointing every 0.3 s so kills land between them.
TINY = TRAIN_TINY.replace("checkpoint_every_s: 1000.0", "checkpoint_every_s: 0.3")


@pytest.fixture(scope="module")
def tiny_preset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    assert "checkpoint_every_s: 0.3" in TINY
    return _write(tmp_path_factory.mktemp("preset") / "tiny.yaml", TINY)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _train_cmd(preset: Path, out: Path, steps: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "nanonav.cli", "train", "--algo", "dqn", "--preset",
            str(preset), "--steps", str(steps), "--out", str(out), "--no-progress", *extra]


def _run(cmd: list[str], **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, **env})


def _check_consistent(out: Path) -> list[dict]:
    """Each episode once and in order; checkpoint, replay and log agree."""
    records = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    episodes = [r["episode"] for r in records if r["type"] == "episode"]
    assert episodes == list(range(1, len(episodes) + 1))
    transitions = [r["transitions"] for r in records]
    assert transitions == sorted(transitions)  # no record from a replayed stretch
    ck = load_checkpoint(out / "checkpoint.pt")
    assert ck.state["episodes"] == len(episodes)
    assert ck.state["metrics_bytes"] == (out / "metrics.jsonl").stat().st_size
    with np.load(out / "replay.npz") as z:
        assert int(z["checkpoint_seq"]) == ck.state["checkpoint_seq"]
        assert 0 < int(z["size"]) <= ck.state["learner"]["transitions"]
    assert not (out / "replay.next.npz").exists()
    return records


@pytest.mark.parametrize("point", ["after_replay", "after_checkpoint"])
def test_injected_kill_between_replay_and_checkpoint_then_resume(
    tmp_path: Path, tiny_preset: Path, point: str
) -> None:
    out = tmp_path / "run"
    killed = _run(_train_cmd(tiny_preset, out, 100_000), NANONAV_FAULT=f"{point}:3")
    assert killed.returncode == -signal.SIGKILL
    ck = load_checkpoint(out / "checkpoint.pt")
    with np.load(out / "replay.next.npz") as z:  # the kill left the next buffer behind
        assert int(z["checkpoint_seq"]) == 3
    assert ck.state["checkpoint_seq"] == (2 if point == "after_replay" else 3)
    target = ck.state["learner"]["transitions"] + 400
    resumed = _run(_train_cmd(tiny_preset, out, target, "--resume"))
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["transitions"] >= target
    _check_consistent(out)


def test_kill_at_random_moments_then_resume_keeps_one_log(tmp_path: Path,
                                                          tiny_preset: Path) -> None:
    out = tmp_path / "run"
    rng = np.random.default_rng(17)
    for _ in range(2):
        resume = ("--resume",) if (out / "checkpoint.pt").exists() else ()
        proc = subprocess.Popen(_train_cmd(tiny_preset, out, 100_000, *resume),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while not (out / "checkpoint.pt").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(float(rng.uniform(0.2, 2.5)))
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    target = load_checkpoint(out / "checkpoint.pt").state["learner"]["transitions"] + 200
    resumed = _run(_train_cmd(tiny_preset, out, target, "--resume"))
    assert resumed.returncode == 0, resumed.stderr
    _check_consistent(out)


def test_first_checkpoint_is_written_before_training(tmp_path: Path, tiny_preset: Path
                                                     ) -> None:
    out = tmp_path / "run"
    killed = _run(_train_cmd(tiny_preset, out, 100_000), NANONAV_FAULT="after_checkpoint:1")
    assert killed.returncode == -signal.SIGKILL
    assert load_checkpoint(out / "checkpoint.pt").state["learner"]["transitions"] == 0
    resumed = _run(_train_cmd(tiny_preset, out, 200, "--resume"))
    assert resumed.returncode == 0, resumed.stderr
    _check_consistent(out)


# ------------------------------------------------------------ refusals (in process, fast)


def test_a_folder_in_use_is_refused_naming_the_holder(tmp_path: Path, tiny_preset: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    out = tmp_path / "run"
    with FolderLock(out):
        code = main(["train", "--preset", str(tiny_preset), "--steps", "64", "--out", str(out),
                     "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert str(out) in err and f"process {os.getpid()}" in err
    assert not (out / "config.json").exists()


def test_a_fresh_run_never_appends_to_another_runs_log(tmp_path: Path, tiny_preset: Path
                                                       ) -> None:
    cfg = config_from_preset(str(tiny_preset), "dqn", seed=1)
    (tmp_path / "metrics.jsonl").write_text('{"type": "episode", "episode": 1}\n')
    with pytest.raises(ValueError, match="already holds a run"):
        train(cfg, Budget(steps=64), tmp_path, progress=False)
    assert (tmp_path / "metrics.jsonl").read_text().count("\n") == 1


@pytest.fixture(scope="module")
def dqn_run(tmp_path_factory: pytest.TempPathFactory, tiny_preset: Path) -> Path:
    out = tmp_path_factory.mktemp("runs") / "dqn"
    cfg = config_from_preset(str(tiny_preset), "dqn", seed=3)
    train(cfg, Budget(steps=96), out, progress=False)
    return out


@pytest.mark.parametrize(("flags", "field"), [
    (["--algo", "idqn"], "algo: 'dqn' -> 'idqn'"),
    (["--seed", "4"], "seed: 3 -> 4"),
    (["--n-envs", "4"], "env.n_envs: 8 -> 4"),
    (["--threads", "2"], "torch_threads: 1 -> 2"),
    (["--preset", "default"], "dqn.batch_size: 32 -> 256"),
])
def test_resume_refuses_options_that_differ_from_the_run(
    dqn_run: Path, flags: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["train", "--out", str(dqn_run), "--resume", "--steps", "200", "--no-progress",
                 *flags])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and field in err and "--resume" in err


def test_resume_with_the_runs_own_options_continues(dqn_run: Path, tiny_preset: Path,
                                                    capsys: pytest.CaptureFixture[str]
                                                    ) -> None:
    code = main(["train", "--out", str(dqn_run), "--resume", "--steps", "160", "--no-progress",
                 "--algo", "dqn", "--seed", "3", "--preset", str(tiny_preset),
                 "--checkpoint-every", "5"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out, parse_constant=_no_constants)
    assert summary["transitions"] >= 160


def _no_constants(name: str) -> None:
    raise AssertionError(f"not strict JSON: {name}")


def test_the_train_summary_is_strict_json_without_episodes(tmp_path: Path, tiny_preset: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    code = main(["train", "--algo", "dqn", "--preset", str(tiny_preset), "--steps", "8",
                 "--out", str(tmp_path / "r"), "--no-progress"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out, parse_constant=_no_constants)
    assert summary["episodes"] == 0 and summary["success_rate_last200"] is None


@pytest.mark.parametrize(("text", "message"), [
    ("dqn: {batch_size: 32.7}", "config.dqn.batch_size: must be an integer, got 32.7"),
    ("dqn: {batch_size: true}", "config.dqn.batch_size: must be an integer, got True"),
    ('dqn: {lr: "abc"}', "config.dqn.lr: must be a finite number, got 'abc'"),
    ("dqn: {lr: .nan}", "config.dqn.lr: must be a finite number"),
    ("env: {reward_overrides: {gama: 1.0}}", "env.reward_overrides.gama: unknown setting"),
    ("env: {reward_overrides: {gamma: yes}}", "reward_overrides.gamma: must be a finite"),
    ("curriculum: {kinds: [1, 2]}", "config.curriculum.kinds: must be a list of strings"),
    ("torch_threads: 0", "config.torch_threads: must be an integer in [1, 1024], got 0"),
    ("checkpoint_every_s: .nan", "config.checkpoint_every_s: must be a finite number"),
    ("dqn: {lr: 1e-3\n  batch_size: 3", "not valid YAML at line"),
    ("dqn: !!python/object:os.system {}", "tags are refused"),
    ("- 1\n- 2", "must be a YAML mapping"),
])
def test_bad_presets_exit_2_with_one_line(tmp_path: Path, text: str, message: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    preset = tmp_path / "bad.yaml"
    preset.write_text(text)
    code = main(["train", "--preset", str(preset), "--steps", "10", "--out",
                 str(tmp_path / "r"), "--print-config"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and message in err, err


def test_train_config_and_budget_refuse_non_finite_values() -> None:
    with pytest.raises(ValueError, match="minutes: must be a finite number"):
        Budget(minutes=float("nan"))
    with pytest.raises(ValueError, match="steps: must be an integer"):
        Budget(steps=10.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"config\.checkpoint_every_s"):
        TrainConfig(checkpoint_every_s=float("nan"))
    with pytest.raises(ValueError, match=r"config\.torch_threads: must be an integer in \[1, "):
        TrainConfig(torch_threads=-5)


# ----------------------------------------------------------------------- checkpoints


def test_a_checkpoint_of_nan_weights_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "nan.pt"
    save_checkpoint(path, Checkpoint({"algo": "dqn"}, {"w": torch.tensor([1.0, float("nan")])}))
    with pytest.raises(CheckpointError, match="weight 'w' holds NaN or inf"):
        load_checkpoint(path)


def test_a_planner_label_must_match_the_network(dqn_run: Path) -> None:
    from nanonav.agents.planner import LearnedPlanner  # registers dqn and idqn
    from nanonav.planners import make_planner

    with pytest.raises(CheckpointError, match="holds a dqn network; idqn flies an idqn"):
        make_planner("idqn", checkpoint=str(dqn_run / "model.pt"))
    assert make_planner("dqn", checkpoint=str(dqn_run / "model.pt")).name == "dqn"
    assert LearnedPlanner.from_checkpoint(dqn_run / "model.pt").name == "dqn"  # no label


def _shipped(name: str) -> Path:
    from nanonav.agents.models import shipped_model

    path = shipped_model(name)
    assert path.is_file(), f"the {name} model must ship with the package"
    return path


@pytest.mark.parametrize(("planner", "model", "why"), [
    ("sgidqn", "dqn", "holds a dqn network that reads no guidance or robots group; sgidqn "
     "flies an idqn network that reads guidance and robots (fly it with --planner dqn, or "
     "give an sgidqn checkpoint)"),
    ("sgidqn", "gidqn", "holds an idqn network that reads no robots group; sgidqn flies an "
     "idqn network that reads guidance and robots (fly it with --planner idqn or gidqn, or "),
    ("gidqn", "idqn", "holds an idqn network that reads no guidance group; gidqn flies an "
     "idqn network that reads guidance (fly it with --planner idqn, or give a gidqn"),
    ("gdqn", "gidqn", "holds an idqn network; gdqn flies a dqn network that reads guidance "
     "(fly it with --planner idqn or gidqn, or give a gdqn checkpoint)"),
    ("dqn-paper", "dqn", "holds a dqn network of the 'sensor' observation; dqn-paper flies "
     "a dqn network of the 'paper' observation"),
    ("idqn", "gdqn", "holds a dqn network; idqn flies an idqn network (fly it with "
     "--planner dqn or gdqn, or give an idqn checkpoint)"),
])
def test_a_navigator_refuses_a_network_it_does_not_fly(planner: str, model: str,
                                                       why: str) -> None:
    from nanonav.planners import make_planner

    path = _shipped(model)
    with pytest.raises(CheckpointError) as err:
        make_planner(planner, checkpoint=str(path))
    assert str(err.value).startswith(f"checkpoint {str(path)!r}: {why}")


def test_what_a_navigator_needs_is_enough() -> None:
    from nanonav.planners import make_planner

    for planner, model in (("dqn", "gdqn"), ("gidqn", "sgidqn"), ("idqn", "idqn-paper")):
        assert make_planner(planner, checkpoint=str(_shipped(model))).name == planner


def _edited(src: Path, dst: Path, edit) -> Path:
    payload = torch.load(src, map_location="cpu", weights_only=True)
    config = json.loads(payload["config_json"])
    edit(config)
    payload["config_json"] = json.dumps(config)
    torch.save(payload, dst)
    return dst


def test_a_relabelled_file_flies_under_its_network_not_its_label(tmp_path: Path) -> None:
    from nanonav.agents.planner import LearnedPlanner
    from nanonav.planners import make_planner

    fake = _edited(_shipped("idqn"), tmp_path / "fake.pt",
                   lambda c: c.update(algo="dqn"))  # an IDQN network labelled dqn
    with pytest.raises(CheckpointError, match="holds an idqn network; dqn flies a dqn"):
        make_planner("dqn", checkpoint=str(fake))
    assert LearnedPlanner.from_checkpoint(fake).name == "idqn"  # eval's name: the network's
    # A layout relabelled to claim guidance: the network would read the rays as guidance.
    fake = _edited(_shipped("dqn"), tmp_path / "guided.pt",
                   lambda c: c["layout"].update(guidance=c["layout"].pop("rays")))
    with pytest.raises(CheckpointError, match="observation layout is not the one its env"):
        make_planner("gdqn", checkpoint=str(fake))


def test_an_empty_prioritized_buffer_restores() -> None:
    from nanonav.agents.buffers import PrioritizedReplayBuffer

    buf = PrioritizedReplayBuffer(16, 3, np.random.default_rng(0))
    buf.load_state_arrays(buf.state_arrays())  # the state of a checkpoint before training
    assert buf.size == 0 and buf.tree.total == 0.0
