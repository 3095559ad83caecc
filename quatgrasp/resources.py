"""Where the bundled models and configs live, in a checkout and in an installed wheel.

One function per resource kind, so no module builds relative paths of its own.
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _bundled(name: str) -> Path:
    """The bundled folder `name`: package data in a wheel, the repository's top folder in a checkout."""
    installed = _PACKAGE / "_data" / name
    if installed.is_dir():
        return installed
    checkout = _PACKAGE.parent / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"bundled folder '{name}' not found beside the quatgrasp package")


def models_dir() -> Path:
    """The bundled `models/` folder (grippers and objects)."""
    return _bundled("models")


def configs_dir() -> Path:
    """The bundled `configs/` folder."""
    return _bundled("configs")


def model_path(relative: str) -> Path:
    """A file inside the bundled `models/` folder, e.g. `model_path("sdh/sdh.xml")`."""
    return models_dir() / relative


def cache_dir() -> Path:
    """Folder for generated artefacts (convex decompositions): `$QUATGRASP_CACHE`, else XDG cache."""
    override = os.environ.get("QUATGRASP_CACHE")
    if override:
        root = Path(override)
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "quatgrasp"
    root.mkdir(parents=True, exist_ok=True)
    return root
