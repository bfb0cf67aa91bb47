"""python/agplan/_core.pyi is what pybind11-stubgen writes for the built core today (a
stale stub fails here; `make stubs` regenerates it)."""
import subprocess
import sys
from pathlib import Path

import pytest

from agplan import _core

TOOL = Path(__file__).resolve().parents[1] / "tools" / "stubgen.py"


@pytest.mark.skipif(not (hasattr(_core, "RrtStarPlanner") and hasattr(_core, "astar_ugv")),
                    reason="the stub describes the full build (with OMPL and A*)")
def test_the_committed_stub_is_a_fresh_generation():
    run = subprocess.run([sys.executable, str(TOOL), "--check"], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]


def test_the_check_fails_on_a_stale_stub(tmp_path, monkeypatch):
    sys.path.insert(0, str(TOOL.parent))
    try:
        import stubgen
    finally:
        sys.path.remove(str(TOOL.parent))
    stale = tmp_path / "_core.pyi"
    stale.write_text("def kernel_isa() -> str: ...\n")
    monkeypatch.setattr(stubgen, "STUB", stale)
    monkeypatch.setattr(stubgen, "generate", lambda: stubgen.HEADER + "GRAVITY: float = 9.81\n")
    assert stubgen.main(["--check"]) == 1
    stale.write_text(stubgen.HEADER + "GRAVITY: float = 9.81\n")
    assert stubgen.main(["--check"]) == 0
