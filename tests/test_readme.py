"""Every ```python block of README.md runs, in order, in one namespace, from the repository root.

A block may be exempted only by a visible ``<!-- not-run: reason -->`` comment on the line right
above its fence, and at most one block may be exempted.  The negative controls show that the runner
reports a broken block (with its line) and refuses a second exemption.
"""

from __future__ import annotations

import re
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_NOT_RUN = 1
_NOT_RUN = re.compile(r"^<!--\s*not-run:\s*(?P<reason>.*?)\s*-->$")


@dataclass(frozen=True)
class Block:
    line: int            # 1-based line of the opening fence
    code: str
    not_run: str | None  # the reason, if the block is exempted


def python_blocks(text: str) -> list[Block]:
    """The ```python blocks of a Markdown text, with their not-run reasons."""
    lines = text.splitlines()
    blocks, i = [], 0
    while i < len(lines):
        if lines[i].strip() == "```python":
            start = i
            j = i + 1
            while j < len(lines) and lines[j].strip() != "```":
                j += 1
            if j == len(lines):
                raise ValueError(f"line {start + 1}: unterminated ```python block")
            prev = lines[start - 1].strip() if start > 0 else ""
            m = _NOT_RUN.match(prev)
            blocks.append(Block(start + 1, "\n".join(lines[start + 1:j]) + "\n", m and (m["reason"] or "")))
            i = j + 1
        else:
            i += 1
    return blocks


def check_exemptions(blocks: list[Block]) -> list[str]:
    """Problems with the not-run markers (empty reason, more than MAX_NOT_RUN)."""
    skipped = [b for b in blocks if b.not_run is not None]
    problems = [f"line {b.line}: not-run marker without a reason" for b in skipped if not b.not_run]
    if len(skipped) > MAX_NOT_RUN:
        problems.append(f"{len(skipped)} blocks marked not-run (lines {[b.line for b in skipped]}); "
                        f"at most {MAX_NOT_RUN} allowed")
    return problems


def run_blocks(blocks: list[Block], source: str = "README.md") -> list[str]:
    """Run the runnable blocks in order in one namespace; return one message per failing block."""
    namespace: dict = {"__name__": "__readme__"}
    failures = []
    for b in blocks:
        if b.not_run is not None:
            continue
        try:
            exec(compile(b.code, f"{source}:{b.line}", "exec"), namespace)
        except Exception:  # noqa: BLE001 - every failure is reported with its block
            failures.append(f"block at {source} line {b.line} failed:\n{traceback.format_exc(limit=3)}")
    return failures


@pytest.mark.slow
def test_readme_python_blocks_run(monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    blocks = python_blocks(README.read_text(encoding="utf-8"))
    assert len(blocks) >= 4, "README lost its Python examples?"
    assert not check_exemptions(blocks)
    failures = run_blocks(blocks)
    assert not failures, "\n".join(failures)
    import matplotlib.pyplot as plt

    plt.close("all")


BROKEN = """# demo

```python
x = 1
```

Some text.

```python
y = x + undefined_name
```

```python
z = 3
```
"""


def test_negative_control_broken_block_is_reported():
    blocks = python_blocks(BROKEN)
    assert [b.line for b in blocks] == [3, 9, 13]
    failures = run_blocks(blocks, "BROKEN")
    assert len(failures) == 1
    assert "line 9" in failures[0] and "NameError" in failures[0] and "undefined_name" in failures[0]


def test_negative_control_exemptions_are_visible_and_limited():
    one = BROKEN.replace("Some text.\n\n", "Some text.\n<!-- not-run: needs a cluster -->\n")
    blocks = python_blocks(one)
    assert [b.not_run for b in blocks] == [None, "needs a cluster", None]
    assert not check_exemptions(blocks)
    assert run_blocks(blocks, "ONE") == []           # the exempted broken block is not run
    two = one.replace("```python\nz = 3", "<!-- not-run: also -->\n```python\nz = 3")
    assert any("at most 1" in p for p in check_exemptions(python_blocks(two)))
    empty = BROKEN.replace("Some text.\n\n", "Some text.\n<!-- not-run: -->\n")
    assert any("without a reason" in p for p in check_exemptions(python_blocks(empty)))
    # a marker that is not right above the fence exempts nothing
    apart = BROKEN.replace("Some text.\n\n", "<!-- not-run: too far -->\nSome text.\n\n")
    assert all(b.not_run is None for b in python_blocks(apart))
