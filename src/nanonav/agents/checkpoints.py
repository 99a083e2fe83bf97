"""Checkpoint files: weights, a JSON config and a format version in one ``torch.save`` file.

Everything that is not a tensor (configs, observation layout, step counters, RNG states) is kept
as a JSON *string*, so the file holds only tensors, strings and ints and is read with
``torch.load(weights_only=True)``: a file whose pickle would build arbitrary objects or run code
is refused. A missing, foreign or corrupt file raises :class:`CheckpointError` with one line.
Writes go to a temporary file first and are moved into place (``os.replace``), so a kill
mid-write never leaves a half checkpoint.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from nanonav.world.files import atomic_write_bytes

FORMAT = "nanonav.agent"
VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint file cannot be used; the message says which file and why."""


#: What a refusal of an unreadable file says would work instead.
WHAT_WORKS = ("a nanonav checkpoint is the model.pt or checkpoint.pt that `nanonav train` "
              "writes into its --out folder")
#: A zip archive's first bytes (``torch.save``'s format) and a pickle's (the legacy format).
_ZIP, _PICKLE = b"PK\x03\x04", b"\x80"


def _unreadable(path: Path, exc: Exception) -> str:
    """What is wrong with a file ``torch.load`` could not read, in words: empty, not a torch
    file at all (JSON, text), a pickle asking for code, a damaged or truncated archive."""
    with open(path, "rb") as fh:
        head = fh.read(16)
    if not head:
        return "the file is empty (a write that never finished?)"
    if not head.startswith((_ZIP, _PICKLE)):
        text = head[:12].decode("utf-8", "replace")
        return f"not a torch checkpoint file (it begins {text!r})"
    reason = str(exc).strip()
    if "weights_only" in reason or "Unsupported global" in reason:
        return "it asks to build objects other than tensors (refused for safety)"
    first = reason.splitlines()[0].split(". ")[0].rstrip(".")[:160] if reason else ""
    kind = "archive" if head.startswith(_ZIP) else "pickle"
    return f"a damaged or truncated torch {kind} ({first or type(exc).__name__})"


@dataclass
class Checkpoint:
    """The contents of a checkpoint.

    Attributes:
        config: JSON-serialisable settings (algo, network, env, learner, ...).
        model: the online network's ``state_dict``.
        state: JSON-serialisable training progress (step counters, RNG states, stage, ...);
            empty in a shipped inference checkpoint.
        tensors: further named ``state_dict``-like entries (target network, optimizer, ...).
    """

    config: dict[str, Any]
    model: dict[str, torch.Tensor]
    state: dict[str, Any] = field(default_factory=dict)
    tensors: dict[str, Any] = field(default_factory=dict)


def save_checkpoint(path: str | os.PathLike[str], ckpt: Checkpoint) -> None:
    """Write ``ckpt`` atomically to ``path`` (parent folders are created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "config_json": json.dumps(ckpt.config, sort_keys=True),
        "state_json": json.dumps(ckpt.state, sort_keys=True),
        "model": {k: v.detach().cpu() for k, v in ckpt.model.items()},
        "tensors": ckpt.tensors,
    }
    buf = io.BytesIO()
    torch.save(payload, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | os.PathLike[str], *, algo: str | None = None) -> Checkpoint:
    """Read a checkpoint with ``weights_only=True``; :class:`CheckpointError` if unusable.

    Refused as well: weights holding NaN or inf (a diverged run must not fly), and, when
    ``algo`` is given (the label a planner will report, ``dqn`` or ``idqn``), a checkpoint of
    another algorithm: results must never carry one network under another's name.
    """
    path = Path(path)
    if not path.is_file():
        what = "is a folder, not a file" if path.is_dir() else "no such file"
        raise CheckpointError(f"checkpoint {str(path)!r}: {what} ({WHAT_WORKS})")
    try:
        with warnings.catch_warnings():  # foreign pickle protocols warn before failing
            warnings.simplefilter("ignore")
            payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # corrupt zip, truncated file, or a pickle asking for code
        raise CheckpointError(f"checkpoint {str(path)!r}: {_unreadable(path, exc)} "
                              f"({WHAT_WORKS})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {str(path)!r}: not a nanonav agent checkpoint "
                              f"(expected format {FORMAT!r})")
    version = payload.get("version")
    if version != VERSION:
        raise CheckpointError(f"checkpoint {str(path)!r}: format version {version!r} is not "
                              f"supported (this nanonav reads version {VERSION})")
    try:
        config = json.loads(payload["config_json"])
        state = json.loads(payload.get("state_json", "{}"))
        model = dict(payload["model"])
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"checkpoint {str(path)!r}: damaged contents ({exc})") from None
    _check_weights(path, model)
    if algo is not None and isinstance(config, dict) and config.get("algo") != algo:
        raise CheckpointError(f"checkpoint {str(path)!r}: holds a {config.get('algo')!r} "
                              f"network, not {algo!r} (use --planner {config.get('algo')} "
                              "with it, or a checkpoint of that algorithm)")
    return Checkpoint(config=config, model=model, state=state,
                      tensors=dict(payload.get("tensors") or {}))


def _check_weights(path: Path, model: dict[str, Any]) -> None:
    """Every entry a tensor, every floating one finite."""
    for name, value in model.items():
        if not isinstance(value, torch.Tensor):
            raise CheckpointError(f"checkpoint {str(path)!r}: damaged contents (weight "
                                  f"{name!r} is not a tensor)")
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise CheckpointError(f"checkpoint {str(path)!r}: weight {name!r} holds NaN or "
                                  "inf (the run diverged; use an earlier checkpoint)")


def export_inference(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
    """Write ``dst``: the weights and config of ``src`` without optimizer or replay state
    (what gets shipped); the progress summary keeps step count and wall clock."""
    ck = load_checkpoint(src)
    learner = ck.state.get("learner", {})
    summary = {"transitions": learner.get("transitions", ck.state.get("transitions")),
               "elapsed_s": ck.state.get("elapsed_s"), "episodes": ck.state.get("episodes"),
               "stage": (ck.state.get("curriculum") or {}).get("stage", ck.state.get("stage"))}
    save_checkpoint(dst, Checkpoint(ck.config, ck.model, summary))


def warm_start(module: torch.nn.Module, weights: dict[str, torch.Tensor]) -> list[str]:
    """Copy a trained network's ``weights`` into ``module`` (a network of the same kind that
    may read more tokens) and return the names copied. A tensor of the same name and shape is
    copied whole; one whose first dimension grew (the positional embeddings, when tokens were
    added after the old ones) gets the old rows and keeps its initial values in the new ones;
    anything else (a new token's embedding) keeps its initialisation. Fine-tuning a shipped
    model this way keeps what it learned and adds what it never saw."""
    own = module.state_dict()
    copied = []
    with torch.no_grad():
        for name, old in weights.items():
            new = own.get(name)
            if new is None or new.dim() != old.dim():
                continue
            if new.shape == old.shape:
                new.copy_(old)
            elif new.shape[1:] == old.shape[1:] and new.shape[0] > old.shape[0]:
                new[: old.shape[0]].copy_(old)
            else:
                continue
            copied.append(name)
    if not copied:
        raise CheckpointError("init_from: the model shares no weights with this network "
                              "(train it with the same --algo and network settings)")
    module.load_state_dict(own)
    return copied
