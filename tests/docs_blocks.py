"""Run a guide in docs/ as a test: its files are written, its commands run (tests/test_docs.py).

A guide's fenced blocks are read in order:

- a block whose info string has ``file=NAME`` (```` ```python file=toy_stay.py ````) is written
  to ``NAME`` in the working folder;
- every line of a ``bash`` block is a command, run in the working folder with this venv's
  Python (``agribot ...``, ``pytest ...``, ``python ...``; ``\\`` continues a line, ``#``
  starts a comment); ``tiny="ARGS"`` in the info string appends ARGS to each ``agribot``
  command of the block (the guide's sizes shrunk for CI), ``rc=N`` expects exit status N
  (default 0) and ``expect="TEXT"`` that TEXT is in the output;
- any other block is prose.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```\s*$", re.S | re.M)
RUNNERS = {"agribot": [sys.executable, "-m", "agribot.cli"], "pytest": [sys.executable, "-m", "pytest"],
           "python": [sys.executable]}  # fmt: skip


@dataclass(frozen=True)
class Block:
    """One fenced block: its language, the ``key=value`` options of its info string, its text."""

    lang: str
    options: dict[str, str] = field(default_factory=dict)
    text: str = ""
    line: int = 0  # where it starts in the guide


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a markdown file, in order."""
    source = path.read_text()
    out = []
    for m in FENCE.finditer(source):
        words = shlex.split(m.group(1)) if m.group(1).strip() else [""]
        options = dict(w.split("=", 1) for w in words[1:] if "=" in w)
        out.append(Block(words[0], options, m.group(2), source.count("\n", 0, m.start()) + 1))
    return out


def files(path: Path) -> dict[str, str]:
    """The guide's files: name -> text."""
    return {b.options["file"]: b.text for b in blocks(path) if "file" in b.options}


def commands(block: Block) -> list[list[str]]:
    """The commands of a ``bash`` block, each as its argument list (tiny arguments appended)."""
    lines, current = [], ""
    for raw in block.text.splitlines():
        line = raw.split(" #", 1)[0].rstrip() if not raw.lstrip().startswith("#") else ""
        current += line.rstrip("\\").strip() + " "
        if not line.endswith("\\"):
            if current.strip():
                lines.append(current.strip())
            current = ""
    out = []
    for line in lines:
        argv = shlex.split(line)
        if argv[0] not in RUNNERS:
            raise ValueError(f"line {block.line}: the docs runner runs agribot, pytest and python, not {argv[0]!r}")
        if argv[0] == "agribot":
            argv += shlex.split(block.options.get("tiny", ""))
        out.append(argv)
    return out


@dataclass(frozen=True)
class Ran:
    """One command the guide ran: its arguments, exit status and output."""

    argv: list[str]
    returncode: int
    output: str


def run_guide(path: Path, workdir: Path, timeout: float = 600.0) -> list[Ran]:
    """Write the guide's files into ``workdir`` and run its commands in order; raise
    AssertionError at the first command whose exit status or output is not the guide's."""
    ran = []
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    for block in blocks(path):
        if "file" in block.options:
            target = workdir / block.options["file"]
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block.text)
        elif block.lang == "bash":
            for argv in commands(block):
                runner = RUNNERS[argv[0]]
                proc = subprocess.run([*runner, *argv[1:]], cwd=workdir, env=env, capture_output=True, text=True,
                                      timeout=timeout)  # fmt: skip
                output = proc.stdout + proc.stderr
                ran.append(Ran(argv, proc.returncode, output))
                want = int(block.options.get("rc", "0"))
                assert proc.returncode == want, (f"{path.name}:{block.line}: {shlex.join(argv)} exited "
                                                 f"{proc.returncode}, not {want}\n{output[-4000:]}")  # fmt: skip
                expect = block.options.get("expect")
                assert expect is None or expect in output, (f"{path.name}:{block.line}: no {expect!r} in\n"
                                                            f"{output[-4000:]}")  # fmt: skip
    return ran
