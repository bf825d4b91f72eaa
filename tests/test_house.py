"""The repository speaks of itself as it is: a front-door README, no path outside the
repository, no narration of its history by session or issue number."""

from __future__ import annotations

import re
import subprocess

from conftest import REPO

OUTSIDE = ('..' + '/shared', 'DESIGN' + '.md')    # written in parts: this file is tracked too
HISTORY = re.compile(r'\bsessions?' r' [0-9]+|\bissues?' r' #?[0-9]+|\(issue' r' [0-9]',
                     re.IGNORECASE)
TEXT = ('.py', '.md', '.txt', '.yaml', '.yml', '.xml', '.cfg', '.toml', '.ini', '.msg')


def _tracked_text_files():
    names = subprocess.run(['git', 'ls-files'], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    return [REPO / n for n in names if n.endswith(TEXT) or n in ('Makefile', '.ci/run')]


def test_nothing_points_outside_the_repository_or_narrates_its_history():
    offenders = []
    for path in _tracked_text_files():
        if not path.is_file():
            continue
        for i, line in enumerate(path.read_text(errors='replace').splitlines(), 1):
            if any(o in line for o in OUTSIDE) or HISTORY.search(line):
                offenders.append(f'{path.relative_to(REPO)}:{i}: {line.strip()[:80]}')
    assert offenders == []


def test_the_readme_is_a_front_door():
    lines = (REPO / 'README.md').read_text().splitlines()
    assert len(lines) <= 120
    commands = [ln.split('#')[0].strip() for ln in lines[:8] if ln.startswith('make ')]
    assert commands == ['make run', 'make test']
