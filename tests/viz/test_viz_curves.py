"""Training-log summaries: the shipped logs keep the curves of the full log."""

from __future__ import annotations

import json
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from nanonav.viz import curves


def _log(n: int = 500) -> list[dict]:
    rng = np.random.default_rng(0)
    recs: list[dict] = [{"type": "stage", "name": "s0", "stage": 0, "time_s": 0.0}]
    for i in range(1, n + 1):
        recs.append({"type": "episode", "episode": i, "time_s": i * 0.1, "transitions": 64 * i,
                     "stage": int(i > n // 2), "return": float(rng.normal(i / 50)),
                     "success": bool(rng.random() < i / n)})
        if i % 100 == 0:
            recs.append({"type": "window", "transitions": 64 * i, "time_s": i * 0.1,
                         "loss": 1.0 / i, "q_mean": i / 100})
    return recs


def test_summary_keeps_update_records_and_the_moving_averages() -> None:
    recs = _log()
    summary = curves.summarise_log(recs, window=50, points=40)
    ups = [r for r in summary if r["type"] == "window"]
    assert ups == [r for r in recs if r["type"] == "window"]
    avg = curves.averaged_series(summary)
    assert 30 <= len(avg["episode"]) <= 40 and avg["episode"][-1] == 500
    raw = curves.episode_series(recs)
    ma = curves.moving_average(raw["success"], 50)
    idx = avg["episode"].astype(int) - 1
    np.testing.assert_allclose(avg["success"], ma[idx], atol=1e-5)
    assert np.all(np.diff(avg["time_s"]) > 0)


def test_summary_cli_writes_atomically_and_refuses_a_missing_log(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]
                                                                ) -> None:
    src = tmp_path / "metrics.jsonl"
    src.write_text("".join(json.dumps(r) + "\n" for r in _log()) + '{"torn": ')
    out = tmp_path / "small.jsonl"
    assert curves.main([str(src), str(out)]) == 0
    assert len(curves.read_log(out)) == len(curves.summarise_log(curves.read_log(src)))
    assert not list(tmp_path.glob(".*tmp"))
    assert curves.main([str(tmp_path / "none.jsonl"), str(out)]) == 2
    assert "no file" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["dqn", "idqn"])
def test_shipped_training_logs_are_small_summaries_that_plot(name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    path = Path(str(files("nanonav") / "models" / f"{name}.train.jsonl"))
    assert path.stat().st_size < 1_000_000
    recs = curves.read_log(path)
    avg = curves.averaged_series(recs)
    assert len(avg["episode"]) > 1000 and avg["success"][-1] > 0.8  # it learned
    assert len(curves.update_series(recs)["loss"]) > 50
    fig = curves.plot_success_reward({name: recs})
    assert fig.axes[1].lines  # the success curve was drawn
