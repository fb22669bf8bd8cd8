"""House rules that can silently erode: the numerics stay free of terminal, file and viewer code."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

NUMERICS = ["se3", "robot", "kinematics", "ik", "sequence", "ptp", "lin", "plan", "controllers",
            "runlog", "simulate", "plant"]
FORBIDDEN = ("click", "yaml", "rerun", "pydantic", "matplotlib")
SRC = Path(__file__).resolve().parent.parent / "ur5traj"


@pytest.mark.parametrize("module", NUMERICS)
def test_numerics_import_no_io_libraries(module):
    code = (f"import sys, ur5traj.{module}; "
            f"print([m for m in {FORBIDDEN!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"ur5traj.{module} pulls in {out.stdout.strip()}"


@pytest.mark.parametrize("module", NUMERICS)
def test_numerics_do_no_file_io(module):
    text = (SRC / f"{module}.py").read_text()
    assert not re.search(r"\bopen\(|\.write_text\(|\.read_text\(|print\(", text)


def test_only_cli_imports_click_and_only_record_imports_rerun():
    for path in SRC.glob("*.py"):
        text = path.read_text()
        if re.search(r"^\s*(import click|from click)", text, re.M):
            assert path.name == "cli.py", path.name
        if re.search(r"^\s*(import rerun|from rerun)", text, re.M):
            assert path.name == "record.py", path.name
        if re.search(r"^\s*(import yaml|from yaml)", text, re.M):
            assert path.name == "task.py", path.name
