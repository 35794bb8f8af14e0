"""Checkpoints: weights plus the metadata to rebuild the model; atomic writes, safe loads."""

from __future__ import annotations

import platform
from pathlib import Path
from typing import Any

import torch

import swarmgnn
from swarmgnn.core.errors import RunError, SwarmgnnError
from swarmgnn.experiment.files import write_atomic_with

FORMAT = "swarmgnn-checkpoint/1"


def versions() -> dict[str, str]:
    import torch_geometric
    import vmas

    return {
        "swarmgnn": swarmgnn.__version__,
        "torch": str(torch.__version__),
        "torch_geometric": str(torch_geometric.__version__),
        "vmas": str(getattr(vmas, "__version__", "unknown")),
        "python": platform.python_version(),
    }


def save_checkpoint(path: Path, meta: dict[str, Any], payload: dict[str, Any]) -> None:
    """Write `{format, meta, payload}` to `path` atomically (a temporary file, fsynced, renamed
    over `path`: a kill leaves the old checkpoint or the new one).

    `meta` holds plain values only (names, sizes, options, versions); `payload` holds
    tensors and state dicts. Both load with `torch.load(weights_only=True)`.
    """
    data = {"format": FORMAT, "meta": meta, "payload": payload}
    write_atomic_with(path, lambda f: torch.save(data, f))


def load_checkpoint(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise RunError(f"checkpoint: no such file {str(path)!r}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a corrupt or foreign file: say so in one line
        raise RunError(
            f"checkpoint: {str(path)!r} is not a readable swarmgnn checkpoint ({type(err).__name__})"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise RunError(f"checkpoint: {str(path)!r} is not a swarmgnn checkpoint (format {FORMAT})")
    return data


def check_compatible(meta: dict[str, Any], expected: dict[str, Any], path: Path) -> None:
    """Refuse a checkpoint whose model or task differs from what the run needs.

    Model options are compared as resolved settings (defaults filled in), so a checkpoint that
    recorded only the options given (as older versions did) matches the same model.
    """
    for key in ("task", "model", "node_dim", "edge_dim", "n_actions", "model_options"):
        have, need = meta.get(key), expected.get(key)
        if key == "model_options":
            have = _resolved_options(meta.get("model"), have)
        if have != need:
            raise RunError(f"checkpoint: {str(path)!r} has {key}={have!r} but this run needs {key}={need!r}")


def _resolved_options(model: Any, options: Any) -> Any:
    from swarmgnn.models import model_config

    try:
        return model_config(model, options).to_dict()
    except SwarmgnnError:  # not a model of this version: compared as recorded
        return options
