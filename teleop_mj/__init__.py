"""teleop_mj: a MuJoCo-backed testbed for bilateral haptic teleoperation."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__version__ = "0.1.0"

# The testbed never renders through MuJoCo (Rerun draws the scene): without this, importing
# mujoco imports glfw, whose library search starts a Python subprocess per candidate
# library on every import. A user's own MUJOCO_GL setting wins.
os.environ.setdefault("MUJOCO_GL", "disable")


def _numba_cache_dir() -> str:
    """A JIT cache directory keyed on the package's sources.

    Numba invalidates a cached function only when its own file changes, not when a
    function it calls (and inlines) in another module does; keying the directory on every
    source file of the package makes a stale kernel impossible.
    """
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "teleop_mj"
    return str(base / f"numba-{digest.hexdigest()[:16]}")


if not os.environ.get("NUMBA_CACHE_DIR"):
    import numba

    numba.config.CACHE_DIR = _numba_cache_dir()
