"""Checkpoint files: round trip, atomic write, refusal of code-running pickles and junk."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import pytest
import torch

from nanonav.agents.checkpoints import Checkpoint, CheckpointError, load_checkpoint, save_checkpoint


def test_round_trip_keeps_config_state_and_tensors(tmp_path: Path) -> None:
    net = torch.nn.Linear(3, 2)
    opt = torch.optim.Adam(net.parameters())
    net(torch.ones(1, 3)).sum().backward()
    opt.step()
    ck = Checkpoint(config={"algo": "idqn", "layout": {"rays": [7, 33]}},
                    model=net.state_dict(), state={"transitions": 12, "rng": {"s": 2**100}},
                    tensors={"optimizer": opt.state_dict()})
    path = tmp_path / "sub" / "a.pt"
    save_checkpoint(path, ck)
    back = load_checkpoint(path)
    assert back.config == ck.config and back.state == ck.state
    for k, v in net.state_dict().items():
        assert torch.equal(back.model[k], v)
    opt2 = torch.optim.Adam(torch.nn.Linear(3, 2).parameters())
    opt2.load_state_dict(back.tensors["optimizer"])
    assert opt2.state_dict()["state"][0]["step"] == 1
    assert [p.name for p in path.parent.iterdir()] == ["a.pt"]  # no temp files left


class _Evil:
    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


def test_pickle_that_would_run_code_is_refused(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.pt"
    torch.save({"format": "nanonav.agent", "version": 1, "x": _Evil(str(marker))}, path)
    with pytest.raises(CheckpointError, match="refused") as err:
        load_checkpoint(path)
    assert not marker.exists()
    assert "\n" not in str(err.value)
    raw = tmp_path / "raw.pkl"
    raw.write_bytes(pickle.dumps(_Evil(str(marker))))
    with pytest.raises(CheckpointError):
        load_checkpoint(raw)
    assert not marker.exists()


@pytest.mark.parametrize("content", [b"", b"not a checkpoint", b"PK\x03\x04garbage"])
def test_corrupt_file_gives_one_line_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "bad.pt"
    path.write_bytes(content)
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    assert "\n" not in str(err.value) and "bad.pt" in str(err.value)


def test_truncated_checkpoint_and_foreign_formats(tmp_path: Path) -> None:
    good = tmp_path / "good.pt"
    save_checkpoint(good, Checkpoint(config={}, model=torch.nn.Linear(2, 2).state_dict()))
    cut = tmp_path / "cut.pt"
    cut.write_bytes(good.read_bytes()[:200])
    with pytest.raises(CheckpointError):
        load_checkpoint(cut)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(CheckpointError, match="not a nanonav agent checkpoint"):
        load_checkpoint(other)
    future = tmp_path / "future.pt"
    torch.save({"format": "nanonav.agent", "version": 99, "config_json": "{}",
                "model": {}}, future)
    with pytest.raises(CheckpointError, match="version 99"):
        load_checkpoint(future)
    with pytest.raises(CheckpointError, match="no such file"):
        load_checkpoint(tmp_path / "missing.pt")


def test_an_unreadable_file_says_what_is_wrong_with_it(tmp_path: Path) -> None:
    # These read 'not a loadable nanonav checkpoint: 101' (a text file), ': EOFError' (an
    # empty one) and, for a JSON file, that it asked to build objects (it did not).
    good = tmp_path / "good.pt"
    save_checkpoint(good, Checkpoint({"algo": "dqn"}, {"w": torch.zeros(2)}))
    files = {"text.pt": b"hello\n", "empty.pt": b"", "model.json": b'{"algo": "dqn"}\n',
             "cut.pt": good.read_bytes()[: good.stat().st_size // 2]}
    expected = {"text.pt": "not a torch checkpoint file (it begins 'hello\\n')",
                "empty.pt": "the file is empty",
                "model.json": "not a torch checkpoint file (it begins '{\"algo\": \"dq')",
                "cut.pt": "a damaged or truncated torch archive (PytorchStreamReader failed"}
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(CheckpointError) as err:
            load_checkpoint(tmp_path / name)
        text = str(err.value)
        assert text.startswith(f"checkpoint {str(tmp_path / name)!r}: {expected[name]}"), text
        assert text.endswith("(a nanonav checkpoint is the model.pt or checkpoint.pt that "
                             "`nanonav train` writes into its --out folder)")
    with pytest.raises(CheckpointError, match="is a folder, not a file"):
        load_checkpoint(tmp_path)


def test_export_inference_drops_training_state(tmp_path: Path) -> None:
    from nanonav.agents.checkpoints import export_inference

    net = torch.nn.Linear(3, 2)
    full = Checkpoint({"algo": "dqn"}, net.state_dict(),
                      {"learner": {"transitions": 7}, "elapsed_s": 1.5, "episodes": 2,
                       "curriculum": {"stage": 1}},
                      {"optimizer": torch.optim.Adam(net.parameters()).state_dict()})
    save_checkpoint(tmp_path / "c.pt", full)
    export_inference(tmp_path / "c.pt", tmp_path / "m.pt")
    m = load_checkpoint(tmp_path / "m.pt")
    assert m.tensors == {} and m.config == {"algo": "dqn"}
    assert m.state == {"transitions": 7, "elapsed_s": 1.5, "episodes": 2, "stage": 1}
    assert torch.equal(m.model["weight"], net.weight)
