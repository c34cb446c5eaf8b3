"""The kernel cache: keyed on the core's sources, shared by every copy of the same sources."""

import os
import shutil
import subprocess
import sys

from references import ROOT

PROBE = """
import numpy as np
import cdpr_workspace.core as core
from cdpr_workspace.core.rays import real_roots
assert core.__file__.startswith({root!r}), core.__file__
real_roots(1.0, -6.0, 11.0, -6.0, np.empty(3))
print(core.KERNEL_CACHE, sum(real_roots.stats.cache_hits.values()), sum(real_roots.stats.cache_misses.values()))
"""


def _probe(tree, cache) -> tuple[str, int, int]:
    """(cache folder, cache hits, cache misses) of one kernel called in a fresh interpreter importing `tree`."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(tree), CDPR_WORKSPACE_CACHE=str(cache))
    out = subprocess.run([sys.executable, "-c", PROBE.format(root=str(tree))], env=env, cwd=tree,
                         capture_output=True, text=True, timeout=600, check=True).stdout.split()
    return out[0], int(out[1]), int(out[2])


def test_copies_of_the_same_sources_share_one_compile_and_an_edit_starts_afresh(tmp_path):
    """A colcon install space or a clean clone holds the same core at another path: it loads the kernels the
    first copy compiled.  A copy whose core differs gets a folder of its own."""
    cache = tmp_path / "cache"
    trees = [tmp_path / name for name in ("a", "b", "edited")]
    for tree in trees:
        shutil.copytree(ROOT / "cdpr_workspace", tree / "cdpr_workspace", ignore=shutil.ignore_patterns("__pycache__"))
    with open(trees[2] / "cdpr_workspace" / "core" / "rays.py", "a") as f:
        f.write("\n# an edit\n")
    folder, hits, misses = _probe(trees[0], cache)
    assert (hits, misses) == (0, 1)  # compiled here
    assert _probe(trees[1], cache) == (folder, 1, 0)  # loaded, although its files live at another path
    edited, hits, misses = _probe(trees[2], cache)
    assert edited != folder and (hits, misses) == (0, 1)
