"""The project speaks of itself, not of how it was written.

No tracked text file (code, comments, tests, scenarios, docs, README) uses development
history: sessions, turns, issue numbers, "the Nth session". A short allow-list keeps the
real uses (a training run resumed in a later session of the program).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".c", ".h", ".sh", ".yml", ".yaml",
                 ".ini", ""}
HISTORY = re.compile(
    r"\bsessions?\b|\bturn\s+\d+\b|\bissues?\s+#?\d+\b|#\d{1,4}\b(?=\s|\)|,|\.)|"
    r"\b(?:first|second|third|\w+th|twenty-\w+)\s+session\b", re.IGNORECASE)
ALLOWED = {
    # a resumed training run: the steps and evaluations of each start of the program
    "agent/train.py": ("sessions of the run", "this session"),
}


def tracked_text_files() -> list[Path]:
    try:
        names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    this = Path(__file__).resolve().relative_to(ROOT).as_posix()
    return [ROOT / n for n in names
            if Path(n).suffix in TEXT_SUFFIXES and n != this and (ROOT / n).is_file()]


def test_no_tracked_text_speaks_of_the_projects_development():
    found = []
    for path in tracked_text_files():
        rel = path.relative_to(ROOT).as_posix()
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        allowed = ALLOWED.get(rel, ())
        for number, line in enumerate(text.splitlines(), 1):
            for match in HISTORY.finditer(line):
                if not any(a in line for a in allowed):
                    found.append(f"{rel}:{number}: {match.group(0)!r} in {line.strip()[:80]}")
    assert not found, "\n".join(found[:40])


def test_no_tracked_text_cites_files_a_user_does_not_have():
    found = []
    for path in tracked_text_files():
        rel = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8", errors="replace")
        for pattern in ("DESIGN.md", "laelaps2-model.md", "../shared", "reference/paper-"):
            if pattern in text:
                found.append(f"{rel}: {pattern}")
    assert not found, "\n".join(found)
