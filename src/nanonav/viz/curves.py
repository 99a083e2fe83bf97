"""Training curves from JSONL training logs (the NP-IDQN paper's Figs. 9 and 10).

A training log is one JSON object per line. Two kinds of record are read, by their keys:

- update records (``"type": "window"``, or any record with a ``loss`` key): the step as
  ``transitions`` (or ``step``, ``global_step``), ``loss``, and the mean Q-value as ``q_mean``
  (or ``mean_q``); drawn as loss and mean-Q curves (Fig. 9);
- episode records (``"type": "episode"``, or a record without ``loss`` that has ``success``
  or ``return``): ``episode`` (else the record's order), ``return`` (or ``episode_return``,
  ``reward``) and ``success``; drawn per episode with a 50-episode moving average (Fig. 10).

This is the ``metrics.jsonl`` that :func:`nanonav.agents.train.train` writes. Other records
(stage changes, config headers) are ignored. A full log holds one record per episode (it grows
with every minute of training), so the logs shipped with the models are *summaries*
(:func:`summarise_log`): every update record, and ``"type": "episode_avg"`` records that carry
the trailing 50-episode averages at a few thousand evenly spaced episodes; they are drawn as
they are (already averaged).
    python -m nanonav.viz.curves runs/idqn/metrics.jsonl src/nanonav/models/idqn.train.jsonl
 This module imports only
NumPy and matplotlib (viz stands on world alone).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nanonav.world.files import atomic_write_text

STEP_KEYS = ("transitions", "step", "global_step", "env_steps")
Q_KEYS = ("q_mean", "mean_q")
RETURN_KEYS = ("return", "episode_return", "reward")
MA_WINDOW = 50


def read_log(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a JSONL log; blank and torn lines are skipped."""
    records = []
    for line in Path(path).read_text().splitlines():
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict):
            records.append(rec)
    return records


def _first(rec: Mapping[str, Any], keys: Sequence[str]) -> Any:
    for k in keys:
        if rec.get(k) is not None:
            return rec[k]
    return None


def update_series(records: Sequence[Mapping[str, Any]]) -> dict[str, NDArray[np.float64]]:
    """``step``, ``loss`` and ``mean_q`` arrays from the update records."""
    ups = [r for r in records if r.get("loss") is not None and r.get("type", "window") == "window"]
    steps = [_first(r, STEP_KEYS) for r in ups]
    return {
        "step": np.array([s if s is not None else i for i, s in enumerate(steps)], dtype=float),
        "loss": np.array([float(r["loss"]) for r in ups]),
        "mean_q": np.array([float(_first(r, Q_KEYS) or np.nan) for r in ups]),
    }


def episode_series(records: Sequence[Mapping[str, Any]]) -> dict[str, NDArray[np.float64]]:
    """``episode``, ``return`` and ``success`` arrays from the episode records (raw ones; a
    summary's ``episode_avg`` records are read by :func:`averaged_series`)."""
    eps = [r for r in records if _is_episode(r)]
    idx = [r.get("episode") for r in eps]
    return {
        "episode": np.array([e if e is not None else i for i, e in enumerate(idx)], dtype=float),
        "return": np.array([float(_first(r, RETURN_KEYS) or np.nan) for r in eps]),
        "success": np.array([float(bool(r.get("success"))) for r in eps]),
    }


def averaged_series(records: Sequence[Mapping[str, Any]]) -> dict[str, NDArray[np.float64]]:
    """``episode``, ``time_s``, ``return`` and ``success`` arrays of a summary's
    ``episode_avg`` records (already ``window``-episode averages)."""
    avg = [r for r in records if r.get("type") == "episode_avg"]
    return {k: np.array([float(r.get(k, np.nan)) for r in avg])
            for k in ("episode", "time_s", "return", "success")}


def summarise_log(records: Sequence[Mapping[str, Any]], window: int = MA_WINDOW,
                  points: int = 2000) -> list[dict[str, Any]]:
    """A small log with the same curves: every update record as it is, then the trailing
    ``window``-episode averages of return and success at ``points`` evenly spaced episodes
    (``"type": "episode_avg"``, with the episode's ``time_s``, ``transitions`` and
    ``stage``)."""
    if points < 1:
        raise ValueError(f"points: must be >= 1, got {points}")
    out = [dict(r) for r in records if r.get("loss") is not None and r.get("type") == "window"]
    eps = [r for r in records if _is_episode(r)]
    if not eps:
        return out
    s = episode_series(eps)
    ret, succ = moving_average(s["return"], window), moving_average(s["success"], window)
    picks = np.unique(np.linspace(0, len(eps) - 1, min(points, len(eps))).round().astype(int))
    for i in picks:
        rec = {"type": "episode_avg", "episode": int(s["episode"][i]), "window": window,
               "return": round(float(ret[i]), 5), "success": round(float(succ[i]), 5)}
        for k in ("time_s", "transitions", "stage"):
            if eps[i].get(k) is not None:
                rec[k] = eps[i][k]
        out.append(rec)
    return out


def write_log(records: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> None:
    """Write records as JSONL atomically (temp file + rename)."""
    atomic_write_text(path, "".join(json.dumps(dict(r)) + "\n" for r in records))


def _is_episode(rec: Mapping[str, Any]) -> bool:
    if "type" in rec:
        return rec["type"] == "episode"
    return rec.get("loss") is None and ("success" in rec or _first(rec, RETURN_KEYS) is not None)


def moving_average(values: Sequence[float], window: int = MA_WINDOW) -> NDArray[np.float64]:
    """Trailing mean over the last ``window`` values (fewer at the start); same length."""
    x = np.asarray(values, dtype=np.float64)
    if window < 1:
        raise ValueError(f"window: must be >= 1, got {window}")
    if x.size == 0:
        return x.copy()
    c = np.cumsum(np.insert(x, 0, 0.0))
    n = np.arange(1, x.size + 1)
    lo = np.maximum(0, n - window)
    return (c[n] - c[lo]) / (n - lo)


def plot_loss_q(logs: Mapping[str, Sequence[Mapping[str, Any]]]) -> Any:
    """Fig. 9: training loss (log scale) and mean Q per update step, one line per agent."""
    import matplotlib.pyplot as plt

    fig, (ax_l, ax_q) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for label, records in logs.items():
        s = update_series(records)
        if s["loss"].size:
            ax_l.plot(s["step"], np.maximum(s["loss"], 1e-12), lw=0.8, label=label)
            ax_q.plot(s["step"], s["mean_q"], lw=0.8, label=label)
    ax_l.set(xlabel="training step", ylabel="TD loss", yscale="log", title="loss")
    ax_q.set(xlabel="training step", ylabel="mean Q", title="mean Q-value")
    for ax in (ax_l, ax_q):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend()
    return fig


def plot_success_reward(
    logs: Mapping[str, Sequence[Mapping[str, Any]]], window: int = MA_WINDOW
) -> Any:
    """Fig. 10: episode return and success per episode with a ``window``-episode average."""
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for label, records in logs.items():
        a = averaged_series(records)
        if a["episode"].size:  # a shipped summary: the averages themselves
            (line,) = ax_r.plot(a["episode"], a["return"], lw=1.4,
                                label=f"{label} ({window}-ep avg)")
            ax_s.plot(a["episode"], a["success"], color=line.get_color(), lw=1.4, label=label)
            continue
        s = episode_series(records)
        if not s["episode"].size:
            continue
        (line,) = ax_r.plot(s["episode"], s["return"], lw=0.4, alpha=0.3)
        ax_r.plot(s["episode"], moving_average(s["return"], window), color=line.get_color(),
                  lw=1.4, label=f"{label} ({window}-ep avg)")
        ax_s.plot(s["episode"], moving_average(s["success"], window), color=line.get_color(),
                  lw=1.4, label=label)
    ax_r.set(xlabel="episode", ylabel="episode return", title="reward")
    ax_s.set(xlabel="episode", ylabel=f"success rate ({window}-ep avg)", ylim=(-0.02, 1.02),
             title="success")
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m nanonav.viz.curves LOG OUT``: write the summary of a training log."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2:
        print("usage: python -m nanonav.viz.curves METRICS.jsonl SUMMARY.jsonl", file=sys.stderr)
        return 2
    if not Path(args[0]).is_file():
        print(f"log: no file {args[0]!r}", file=sys.stderr)
        return 2
    summary = summarise_log(read_log(args[0]))
    write_log(summary, args[1])
    print(f"{args[1]}: {len(summary)} records")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
