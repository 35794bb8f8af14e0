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


def load_checkpoint(path: Path, mmap: bool = False) -> dict[str, Any]:
    """`{format, meta, payload}` of the checkpoint file `path`, read with `weights_only`; with `mmap`
    the payload's tensors stay in the file until used (cheap when only `meta` is wanted). A missing,
    foreign or corrupt file is one `RunError`."""
    if not path.is_file():
        raise RunError(f"checkpoint: no such file {str(path)!r}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True, mmap=mmap)
    except Exception as err:  # a corrupt or foreign file: say so in one line
        raise RunError(
            f"checkpoint: {str(path)!r} is not a readable swarmgnn checkpoint ({type(err).__name__})"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise RunError(f"checkpoint: {str(path)!r} is not a swarmgnn checkpoint (format {FORMAT})")
    return data


# What a checkpoint must share with the run that loads it. Evaluating needs the same task, model
# and feature and action sizes (another team size is what `eval --agents` is for); resuming
# training needs the same team size and learner too.
MODEL_KEYS = ("task", "model", "model_options", "node_dim", "edge_dim", "n_actions", "action_space")
RESUME_KEYS = ("task", "n_agents", "learner", *MODEL_KEYS[1:])
# Where checkpoints written before a key was recorded keep it: in the config they saved.
_IN_CONFIG = {"n_agents": ("task", "n_agents"), "learner": ("learner", "name")}
_UNKNOWN = object()


def check_compatible(
    meta: dict[str, Any], expected: dict[str, Any], path: Path, keys: tuple[str, ...] = RESUME_KEYS
) -> None:
    """Refuse a checkpoint whose `keys` (of `MODEL_KEYS`, `RESUME_KEYS`) differ from what the run needs
    (`expected`, from `build.model_meta`), as one `RunError` naming the first that differs.

    Model options are compared as resolved settings (defaults filled in), so a checkpoint that
    recorded only the options given (as older versions did) matches the same model. A key that an
    older checkpoint did not record is read from the config it saved, and is allowed where that
    has none either.
    """
    for key in keys:
        have = _recorded(meta, key)
        if have is _UNKNOWN or key not in expected:
            continue
        need = expected[key]
        if key == "model_options":
            have = _resolved_options(meta.get("model"), have)
        if key == "action_space":
            have, need = _sizeless(have), _sizeless(need)
        if have != need:
            where, have, need = _first_difference(key, have, need)
            raise RunError(
                f"checkpoint: {str(path)!r} was saved with {where}={have!r}; this run needs {where}={need!r}"
            )


def _sizeless(space: Any) -> Any:
    """An action space's record without the bound that only sizes padding: edge-choice heads score
    each candidate edge with weights that do not depend on `max_candidates` (data_distribution's
    grows with the team), so a policy runs at any bound."""
    if isinstance(space, dict) and space.get("type") == "EdgeChoiceActions":
        return {k: v for k, v in space.items() if k != "max_candidates"}
    return space


def _recorded(meta: dict[str, Any], key: str) -> Any:
    if key in meta:
        return meta[key]
    section, name = _IN_CONFIG.get(key, (None, None))
    config = meta.get("config")
    if section is not None and isinstance(config, dict) and isinstance(config.get(section), dict):
        return config[section].get(name, _UNKNOWN)
    return _UNKNOWN


def _first_difference(where: str, have: Any, need: Any) -> tuple[str, Any, Any]:
    """The innermost key path at which two (nested) mappings first differ, and the two values there."""
    if isinstance(have, dict) and isinstance(need, dict):
        for key in [*need, *(k for k in have if k not in need)]:
            if have.get(key, _UNKNOWN) != need.get(key, _UNKNOWN):
                if key not in have or key not in need:
                    return f"{where}.{key}", have.get(key), need.get(key)
                return _first_difference(f"{where}.{key}", have[key], need[key])
    return where, have, need


def _resolved_options(model: Any, options: Any) -> Any:
    from swarmgnn.models import model_config

    try:
        return model_config(model, options).to_dict()
    except SwarmgnnError:  # not a model of this version: compared as recorded
        return options
