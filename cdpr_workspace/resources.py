"""Where the bundled robot files and bags live (source tree or installed share/)."""

from __future__ import annotations

import os
import pathlib
import sys


def _candidates() -> list[pathlib.Path]:
    here = pathlib.Path(__file__).resolve().parent
    return [here.parent / "config", pathlib.Path(sys.prefix) / "share" / "cdpr_workspace" / "config"]


def config_dir() -> pathlib.Path:
    """Directory holding the bundled robot YAML files."""
    for path in _candidates():
        if path.is_dir():
            return path
    raise FileNotFoundError("bundled config/ directory not found; reinstall with `make setup`")


def bundled_robot(name: str = "ipanema1.yaml") -> str:
    """Path of a bundled robot file."""
    return os.fspath(config_dir() / name)


def data_dir() -> pathlib.Path:
    """Directory of the bundled pose bags (test/data in the source tree)."""
    return pathlib.Path(__file__).resolve().parent.parent / "test" / "data"
