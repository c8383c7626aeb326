"""Checkpoints: everything a run needs to continue exactly where it was saved.

A checkpoint is written between two epochs: network and target weights, the optimiser, the
replay memory, the random generators, the counters and the best weights so far. It is written
to a temporary file and renamed over the old one, so a run killed while saving keeps the
previous checkpoint intact.

Numpy arrays are stored as tensors (tagged, and turned back on load), so that checkpoints load
with `torch.load(weights_only=True)`: no pickled code runs when a checkpoint is opened.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from asv_agent.errors import InputError

_NUMPY_TAG = "__numpy__"


def _encode(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return {_NUMPY_TAG: torch.from_numpy(np.ascontiguousarray(value))}
    if isinstance(value, dict):
        return {key: _encode(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_encode(item) for item in value)
    return value


def _decode(value: Any) -> Any:
    if isinstance(value, dict):
        if set(value) == {_NUMPY_TAG}:
            return value[_NUMPY_TAG].numpy()
        return {key: _decode(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_decode(item) for item in value)
    return value


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> None:
    """Write `payload` atomically (temporary file, fsync, rename)."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.tmp")
    with open(temporary, "wb") as handle:
        torch.save(_encode(payload), handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "no checkpoint to resume from")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several kinds for a damaged file
        raise InputError(str(path), f"cannot read the checkpoint: {error}") from None
    return _decode(payload)
