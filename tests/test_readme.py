"""The README's first commands stay true: the main job, the test command CI runs, the CLI table."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _code_blocks(text: str) -> list[str]:
    return [b.strip() for b in re.findall(r"```bash\n(.*?)```", text, flags=re.S)]


def test_first_commands_are_the_main_job_and_the_tests():
    """The README opens with the install+`hexkit paper` command, then the test command."""
    blocks = _code_blocks((ROOT / "README.md").read_text())
    assert "pip install ." in blocks[0] and "hexkit paper" in blocks[0]
    assert "pytest" in blocks[1]


def test_ci_runs_the_readme_test_command():
    """.ci/run runs the README's pytest invocation verbatim and installs the same extras."""
    readme_test = _code_blocks((ROOT / "README.md").read_text())[1]
    install, pytest_cmd = [part.strip() for part in readme_test.split("&&")]
    ci = (ROOT / ".ci" / "run").read_text()
    assert pytest_cmd in ci
    extras = re.search(r'"\.\[(.*?)\]"', install).group(1)
    assert f'".[{extras}]"' in ci


def test_cli_table_lists_every_subcommand():
    """Every registered `hexkit` subcommand appears in the README's command table."""
    from hexkit.cli import build_parser

    text = (ROOT / "README.md").read_text()
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"`hexkit {name}" in text, name
