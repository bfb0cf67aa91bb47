"""The README's quick start as a new user runs it: `make demo` twice, then the command line
from the virtual environment."""
import re
import shlex
from pathlib import Path

from agplan.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _recipe(target: str) -> list:
    """The command lines of a Makefile target's recipe."""
    text = (ROOT / "Makefile").read_text()
    m = re.search(rf"^{re.escape(target)}:[^\n]*\n((?:\t[^\n]*\n)+)", text, re.M)
    assert m, f"no target {target} in the Makefile"
    return [line.strip() for line in m.group(1).splitlines()]


def test_make_demo_runs_twice(tmp_path):
    (line,) = _recipe("demo")
    argv = shlex.split(line)
    assert argv[0] == "$(VENV)/bin/agplan"
    args = argv[1:]
    k = args.index("--out")
    args[k + 1] = str(tmp_path / "demo")
    # The demo's own request at a budget a test affords.
    small = args + ["--particles", "20", "--iterations", "2", "--no-plots", "--quiet"]
    assert main(small) == 0
    assert main(small) == 0, "a second `make demo` must succeed too"


def test_readme_says_how_to_reach_the_command():
    quick = (ROOT / "README.md").read_text().split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert ".venv/bin/agplan" in quick and "source .venv/bin/activate" in quick
    assert "pip install '.[nlp]'" in quick   # and what that costs: a rebuild of the core
