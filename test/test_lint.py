"""The code passes ruff with the repository's configuration (ruff.toml)."""

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_ruff_check_passes():
    command = [sys.executable, '-m', 'ruff', 'check', '--no-cache']
    result = subprocess.run(
        [*command, 'cylinder_hydro', 'test', 'setup.py'],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, f'ruff check failed:\n{result.stdout}\n{result.stderr}'


# Words that tell the history of the work instead of the product as it is: sessions,
# numbered passes, issue numbers, the machine of the day. The product's docs, docstrings
# and comments are in the present tense; the history is in git log.
_HISTORY = re.compile(
    r'\bsessions?\b|\bissues? #?\d+|\b(third|fourth|fifth|sixth|seventh|eighth) (pass|session)'
    r'\b|\b(first|second|third|fourth|fifth|sixth) pass \(|\bwork items?\b'
    r'|\b2-core VM\b|\bthis shared\b|\bpreviously\b',
    re.IGNORECASE,
)


def test_docs_and_comments_tell_no_history():
    files = subprocess.run(
        ['git', 'ls-files', '--cached', '--others', '--exclude-standard', '--',
         'README.md', 'docs', 'cylinder_hydro', 'test', 'config', 'dev', 'setup.py'],
        cwd=REPO, capture_output=True, text=True, check=True,
    ).stdout.split()
    assert 'README.md' in files and 'test/test_lint.py' in files
    hits = []
    for name in files:
        path = REPO / name
        if name == 'test/test_lint.py' or path.suffix not in {'.md', '.py', '.yaml', ''}:
            continue  # this file holds the pattern itself
        for number, line in enumerate(path.read_text(errors='replace').splitlines(), 1):
            if _HISTORY.search(line):
                hits.append(f'{name}:{number}: {line.strip()}')
    assert not hits, 'history in the docs or comments:\n' + '\n'.join(hits)


def test_the_history_check_finds_what_it_looks_for():
    for text in ('measured in the third session', 'Fourth pass (issue 4)', 'see issue #12',
                 'on this shared 2-core VM', 'as previously stated'):
        assert _HISTORY.search(text), text
    for text in ('a pytest run', 'the second pass of coupled_run', 'passes the check'):
        assert not _HISTORY.search(text), text
