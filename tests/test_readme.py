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


def test_license_and_citation_match_the_readme():
    """LICENSE is the MIT text pyproject declares; CITATION.cff cites the paper with the title
    and DOI the README gives (the title as in the paper's own text)."""
    assert re.search(r'license = \{ text = "MIT" \}', (ROOT / "pyproject.toml").read_text())
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    cff = (ROOT / "CITATION.cff").read_text()  # read as text: PyYAML is not a test dependency
    paper = cff.split("references:", 1)[1]
    title = re.search(r'^\s+title: "(.+)"$', paper, flags=re.M).group(1)
    doi = re.search(r"^\s+doi: (\S+)$", paper, flags=re.M).group(1)
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert f'"{title}"' in readme and f"doi:{doi}" in readme
    assert re.findall(r"family-names: (\w+)", paper) == ["Huang", "Pool", "Stroosma", "Chu", "Mulder"]


def test_files_the_readme_points_to_exist():
    """The example files and documents the README names are in the repository."""
    text = (ROOT / "README.md").read_text()
    for rel in re.findall(r"`((?:examples|docs)/[\w./-]+\.(?:py|csv|md))`", text):
        assert (ROOT / rel).is_file(), rel
