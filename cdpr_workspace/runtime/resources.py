"""Where the bundled robot files, pose bags and message definitions live.

Looked up in this order: the ament index (a colcon install space, found through
`ament_index_python` or AMENT_PREFIX_PATH), the venv's `share/` (`make setup`),
then the source tree (running from a checkout).
"""

from __future__ import annotations

import os
import pathlib
import sys

SOURCE_ROOT = pathlib.Path(__file__).resolve().parents[2]
#: Where each installed share/ folder of ours comes from in the source tree.
_SOURCE_SHARE = {
    "cdpr_workspace": {"config": SOURCE_ROOT / "config", "bags": SOURCE_ROOT / "test" / "data"},
    "cdpr_workspace_msgs": {"msg": SOURCE_ROOT / "msg_defs" / "msg", "srv": SOURCE_ROOT / "msg_defs" / "srv"},
}


def _share_dirs(package: str) -> list[pathlib.Path]:
    found: list[pathlib.Path] = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            found.append(pathlib.Path(get_package_share_directory(package)))
        except (PackageNotFoundError, ValueError, LookupError, OSError):  # OSError: no AMENT_PREFIX_PATH
            pass
    except ImportError:
        pass
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            found.append(pathlib.Path(prefix) / "share" / package)
    found.append(pathlib.Path(sys.prefix) / "share" / package)
    return found


def share_path(package: str, sub: str) -> pathlib.Path:
    """An installed (or source-tree) folder `sub` of `package`'s share directory."""
    candidates = [d / sub for d in _share_dirs(package)]
    source = _SOURCE_SHARE.get(package, {}).get(sub)
    if source is not None:
        candidates.append(source)
    for path in candidates:
        if path.is_dir():
            return path
    looked = ", ".join(os.fspath(p) for p in candidates)
    raise FileNotFoundError(f"{package}'s {sub}/ not found (looked in {looked}); install with `make setup` "
                            "or `colcon build` and source the install space")


def config_dir() -> pathlib.Path:
    """Directory holding the bundled robot YAML files."""
    return share_path("cdpr_workspace", "config")


def bundled_robot(name: str = "ipanema1.yaml") -> str:
    """Path of a bundled robot file."""
    return os.fspath(config_dir() / name)


def data_dir() -> pathlib.Path:
    """Directory of the bundled pose bags (installed as share/cdpr_workspace/bags)."""
    return share_path("cdpr_workspace", "bags")


def interface_file(relative: str) -> pathlib.Path:
    """A message or service definition of cdpr_workspace_msgs, such as 'msg/WorkspaceDistance.msg'."""
    sub, _, name = relative.partition("/")
    return share_path("cdpr_workspace_msgs", sub) / name
