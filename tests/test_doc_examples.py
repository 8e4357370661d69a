"""Every shell example of the README and the documentation site runs, and prints what it
shows: each fenced `sh` block is run in a temporary folder of its own, as real `avoidctl`
processes. A block that shows output does so under a command line starting with `$ `;
each line shown must be in what that command printed, in that order (spaces may differ).
A block that cannot run here begins with `# not run: why` and is skipped under that
name; the README's blocks marked for .ci/run (`<!-- ci: ... -->`) are run there."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from conftest import skip_for_missing_extra

ROOT = Path(__file__).resolve().parents[1]
# The pages docs/gen/hook.py writes at each build: generated, with no examples of their own.
GENERATED = {"cli.md", "profile-reference.md", "measurements.md"}
NOT_RUN = "# not run:"
CI_MARK = "<!-- ci:"
# `avoidctl` on the examples' PATH: the entry point pip's console script runs, in this
# interpreter, with the packages AVOIDCTL_TEST_HIDE names hidden (as cli_server does).
SHIM = """#!{python}
import os
import sys

for name in filter(None, os.environ.get("AVOIDCTL_TEST_HIDE", "").split(",")):
    sys.modules[name] = None
if __name__ == "__main__":  # as pip's console script: worker processes import this file
    from avoidctl.cli import main

    sys.argv[0] = "avoidctl"
    main()
"""
BLOCK_TIMEOUT_S = 600  # a simulated study is the longest: trials run in real time


@dataclass
class Step:
    """One command of a block, and the lines it is shown to print."""

    command: str
    shown: list[str] = field(default_factory=list)


@dataclass
class Block:
    page: str
    line: int  # of its opening fence
    text: str
    skip: str | None  # why it is not run here, or None

    @property
    def name(self) -> str:
        return f"{self.page}:{self.line}"


def pages() -> list[Path]:
    docs = sorted(p for p in (ROOT / "docs").glob("*.md") if p.name not in GENERATED)
    return [ROOT / "README.md", *docs]


def blocks(text: str, page: str) -> list[Block]:
    """The `sh` blocks of a Markdown text, with why each is skipped, if it is."""
    found = []
    lines = text.split("\n")
    index = 0
    while index < len(lines):
        if lines[index].strip() == "```sh":
            start = index
            indent = len(lines[index]) - len(lines[index].lstrip())  # a fence in a list item
            index += 1
            body = []
            while index < len(lines) and lines[index].strip() != "```":
                body.append(lines[index][indent:])
                index += 1
            previous = lines[start - 1] if start else ""
            skip = None
            if previous.startswith(CI_MARK):
                skip = "run by .ci/run as the README gives it"
            elif body and body[0].startswith(NOT_RUN):
                skip = body[0].removeprefix(NOT_RUN).strip()
            found.append(Block(page, start + 1, "\n".join(body), skip))
        index += 1
    return found


def steps(text: str) -> list[Step]:
    """A block's commands: each `$ ` line (continued by a trailing backslash) with the lines
    shown under it; in a block without `$ `, the whole block is one script."""
    lines = text.split("\n")
    if not any(line.startswith("$ ") for line in lines):
        return [Step(text)]
    found: list[Step] = []
    continuing = False
    for line in lines:
        if continuing:
            found[-1].command += "\n" + line
            continuing = line.endswith("\\")
        elif line.startswith("$ "):
            found.append(Step(line[2:]))
            continuing = line.endswith("\\")
        elif found and line.strip():
            found[-1].shown.append(line)
    return found


def _words(line: str) -> str:
    return " ".join(line.split())


def missing(shown: list[str], printed: str) -> str | None:
    """The first line shown that is not in the output, in order, or None."""
    lines = [_words(line) for line in printed.splitlines()]
    at = 0
    for line in shown:
        want = _words(line)
        while at < len(lines) and lines[at] != want:
            at += 1
        if at == len(lines):
            return line
        at += 1
    return None


def run_block(block: Block, folder: Path) -> None:
    """Run the block's steps in `folder`; an AssertionError names what failed."""
    for shipped in ("examples", "motions"):  # as in a checkout, which the pages assume
        shutil.copytree(ROOT / shipped, folder / shipped)
    tools = folder / ".bin"
    tools.mkdir()
    shim = tools / "avoidctl"
    shim.write_text(SHIM.format(python=sys.executable))
    shim.chmod(0o755)
    env = {
        **os.environ,
        "PATH": f"{tools}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        "AVOIDCTL_CONFIG_DIR": str(folder / ".config"),
        "AVOIDCTL_DATA_DIR": str(folder / ".data"),
        "COLUMNS": "120",
        "NO_COLOR": "1",
        "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    for step in steps(block.text):
        done = subprocess.run(
            ["bash", "-e", "-c", step.command],
            cwd=folder,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=BLOCK_TIMEOUT_S,
        )
        if done.returncode != 0:
            skip_for_missing_extra(done.stdout)  # an example of an extra this machine lacks
        assert done.returncode == 0, (
            f"{block.name}: `{step.command}` exited {done.returncode}:\n{done.stdout}"
        )
        line = missing(step.shown, done.stdout)
        assert line is None, (
            f"{block.name}: `{step.command}` did not print, in order, the line\n  {line}\n"
            f"it printed:\n{done.stdout}"
        )


ALL = [block for page in pages() for block in blocks(page.read_text(), page.name)]


@pytest.mark.parametrize("block", ALL, ids=[block.name for block in ALL])
def test_example(block: Block, tmp_path: Path) -> None:
    if block.skip is not None:
        pytest.skip(f"{block.name}: {block.skip}")
    run_block(block, tmp_path)


def test_every_page_has_its_examples_found() -> None:
    """The runner sees the blocks: each page with a ```sh fence has as many blocks."""
    for page in pages():
        text = page.read_text()
        fences = len(re.findall(r"^\s*```sh\s*$", text, flags=re.MULTILINE))
        assert len(blocks(text, page.name)) == fences, page.name
    assert sum(block.skip is None for block in ALL) >= 10


def test_a_failing_command_fails(tmp_path: Path) -> None:
    block = blocks("```sh\navoidctl replay no-such-log.csv\n```\n", "t.md")[0]
    with pytest.raises(AssertionError, match="exited 2"):
        run_block(block, tmp_path)


def test_output_that_no_longer_matches_fails(tmp_path: Path) -> None:
    """The friend's first strike is at frame 35 (3.5 s): shown at another frame, it fails;
    shown as it is, it passes."""
    text = (
        "```sh\n$ avoidctl replay examples/friend_hand_stays.csv -r friend -d high\n"
        "│ {frame}    │ 3.50   │ strike │ 0.258     │ 0.7732 │\n```\n"
    )
    (tmp_path / "right").mkdir()
    run_block(blocks(text.format(frame=35), "t.md")[0], tmp_path / "right")
    (tmp_path / "wrong").mkdir()
    with pytest.raises(AssertionError, match="did not print"):
        run_block(blocks(text.format(frame=36), "t.md")[0], tmp_path / "wrong")


def test_skipped_by_name() -> None:
    text = "```sh\n# not run: needs a real arm\navoidctl run\n```\n"
    assert blocks(text, "t.md")[0].skip == "needs a real arm"
