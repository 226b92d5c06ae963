"""The per-sample cores, optionally compiled by mypyc: the same Python source, run as C.

The cores stay plain Python: every equation is written once, in the ``.py`` files, and runs as it
is. ``scripts/compile_cores.py`` (called by ``scripts/setup_venv.sh``) can also compile the modules
of :data:`MODULES` with mypyc — mypy's own compiler, which the mypy and black projects ship their
releases with — into ``<venv>/compiled/``. A package whose ``__init__`` calls :func:`use_compiled`
then imports those modules from there, and the rest of the package from its sources.

Compiled code computes bit for bit what the interpreter computes (IEEE doubles, the same libm,
Python's semantics for ``%``, ``round`` and ``int``; ``tests/workspace/test_compiled.py`` checks a
closed-loop run both ways), so the node graph, the study and the tests give the same numbers either
way; only the speed differs (docs/study.md, "Speed and scaling").

The compiled modules are used only all together and only while they match their sources: the
build writes a manifest of each source's SHA-256, and if any source has changed since (or
``PI2AAN_PURE_PYTHON=1`` is set, or there is no build), every package imports its sources, with a
warning in the stale case. Mixing is never allowed, since compiled modules call each other's
classes natively. So each build lives in a directory of its own (``<venv>/compiled/<build>/``) that
a rebuild does not touch: a process that read the manifest before the rebuild goes on importing
from the build it started with. The newest few builds are kept (``compile_cores.py`` prunes).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import sys
import sysconfig
import warnings
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

__all__ = ["MODULES", "PURE_ENV", "build_status", "compiled_dir", "compiled_status", "missing_build_tool",
           "source_path", "use_compiled"]

#: the modules of the per-sample path (the closed loop's simulation and its sample clock, phase
#: estimator, learner loop, impedance law and session timeline), by package, compiled together so
#: that they call each other natively.
#: Modules whose cost is numpy's (per-stride or per-session work: the learners, the analysis) or
#: that only the graph uses (the nodes) are left as they are.
MODULES: tuple[str, ...] = (
    "gait_phase.oscillator",
    "gait_phase.compensator",
    "gait_phase.convergence",
    "gait_phase.segmentation",
    "gait_phase.heel_strike_timing",
    "gait_phase.estimator",
    "orthosis_sim.plant",
    "orthosis_sim.events",
    "orthosis_sim.human",
    "orthosis_sim.simulation",
    "orthosis_sim.stepper",
    "pi2aan_controller.impedance",
    "pi2aan_controller.target",
    "pi2aan_controller.pi2",
    "pi2aan_controller.learning_loop",
    "pi2aan_controller.impedance_loop",
    "training_session.target_builder",
    "training_session.timeline",
    "insilico_study.closed_loop",
)

#: set to 1 to run the Python sources even where a compiled build exists
PURE_ENV = "PI2AAN_PURE_PYTHON"

MANIFEST = "manifest.json"


def compiled_dir() -> Path:
    """Where this interpreter's build lives: ``<venv>/compiled`` (the build is specific to it)."""
    return Path(sys.prefix) / "compiled"


def source_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def source_path(src: Path, module: str) -> Path:
    """The source of ``module`` in the workspace's ``src/`` (``src/<package>/<package>/<module>.py``)."""
    return src / module.split(".")[0] / (module.replace(".", "/") + ".py")


def missing_build_tool() -> str | None:
    """What the build lacks here, if anything: mypyc or a C compiler (None: it can be built)."""
    if importlib.util.find_spec("mypyc") is None:
        return "mypyc is not installed"
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(cc) is None:
        return f"no C compiler ({cc})"
    return None


@lru_cache(maxsize=1)
def compiled_status() -> tuple[bool, str, Path | None]:
    """(use the build?, why, its directory): decided once per process, for every package alike."""
    return build_status(compiled_dir(), os.environ)


def build_status(d: Path, env: Mapping[str, str]) -> tuple[bool, str, Path | None]:
    """Whether the build that ``d``'s manifest names may be used: it exists, is for this interpreter
    and these modules, every source still has the digest it was built from, and ``env`` does not
    ask for the sources."""
    if env.get(PURE_ENV, "") not in ("", "0"):
        return False, f"{PURE_ENV} is set", None
    try:
        manifest = json.loads((d / MANIFEST).read_text())
    except FileNotFoundError:
        return False, f"no compiled build in {d}", None
    except (OSError, ValueError) as exc:
        return False, f"{d / MANIFEST} is unreadable ({exc})", None
    if manifest.get("python") != sys.version or manifest.get("modules", {}).keys() != set(MODULES):
        return False, f"the build in {d} is for another interpreter or module list", None
    build = d / str(manifest.get("build", ""))
    if not manifest.get("build") or not build.is_dir():
        return False, f"the build that {d / MANIFEST} names is missing", None
    for _, entry in manifest["modules"].items():
        source = Path(entry["source"])
        try:
            current = source_digest(source)
        except OSError:
            current = ""
        if current != entry["sha256"]:
            warnings.warn(
                f"compiled cores in {d} are out of date: {source} changed since they were built; "
                "running the Python sources (scripts/setup_venv.sh recompiles)",
                RuntimeWarning, stacklevel=4,  # the package __init__ that asked (via use_compiled)
            )
            return False, f"{source} changed since the build", None
    return True, f"compiled build {build}", build


def use_compiled(package: str, path: list[str]) -> list[str]:
    """A package's ``__path__`` with the compiled build in front of its sources, if it is used.

    Call as ``__path__ = use_compiled(__name__, __path__)`` at the top of the package's
    ``__init__``, before it imports its own modules."""
    ok, _, build = compiled_status()
    if not ok or build is None:
        return path
    if str(build) not in sys.path:
        sys.path.append(str(build))  # the build's shared library is a top-level module
    return [str(build / package), *path]
