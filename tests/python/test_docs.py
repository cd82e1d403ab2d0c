"""The documentation a user clones: the README fits a page, its quick start holds the two commands,
every link of the README and of docs/ resolves inside the repository (files and heading anchors),
and no user-facing text (the docs, every `qcar --help`, the FMUs' documentation) points outside
it, to the contract files that only the project's developers have beside their checkout."""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import pytest

from conftest import FMU_PATHS, QCAR_BIN, REPO

DOCS = sorted([REPO / "README.md", *(REPO / "docs").rglob("*.md")])
# What a text outside the repository looks like: the contract folder beside the checkout.
OUTSIDE = re.compile(r"\.\./shared|shared/spec|shared/seed")


def _without_code_blocks(text: str) -> str:
    return re.sub(r"```.*?```", "", text, flags=re.S)


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to dashes."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = _without_code_blocks(path.read_text())
    return {_anchor(h) for h in re.findall(r"^#+\s+(.*)$", text, re.M)}


def test_the_readme_fits_a_page_and_its_quick_start_holds_the_two_commands():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", section, re.S)
    assert len(blocks) == 1, blocks
    commands = [line for line in blocks[0].splitlines() if line.strip()]
    assert commands == ["bash scripts/study.sh", "bash scripts/test.sh"]


def test_the_docs_index_links_every_page_of_docs():
    index = (REPO / "docs" / "README.md").read_text()
    linked = {(REPO / "docs" / link.split("#")[0]).resolve()
              for link in re.findall(r"\]\(([^)\s#]+)[^)]*\)", index)}
    pages = {p.resolve() for p in (REPO / "docs").rglob("*.md") if p.name != "README.md"}
    assert pages - linked == set()


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_link_resolves_inside_the_repository(path):
    text = _without_code_blocks(path.read_text())
    assert not OUTSIDE.search(path.read_text()), f"{path.name} points outside the repository"
    broken = []
    for link in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", link):
            continue
        target, _, anchor = link.partition("#")
        resolved = (path.parent / target).resolve() if target else path
        if REPO.resolve() not in [resolved, *resolved.parents]:
            broken.append(f"{link}: outside the repository")
        elif not resolved.exists():
            broken.append(f"{link}: no such file")
        elif anchor and resolved.suffix == ".md" and anchor not in _anchors(resolved):
            broken.append(f"{link}: no heading #{anchor}")
    assert broken == []


def _subcommands() -> list[str]:
    out = subprocess.run([str(QCAR_BIN), "--help"], capture_output=True, text=True, check=True).stdout
    commands = out.split("Commands:", 1)[1].split("Options:", 1)[0]
    return [line.split()[0] for line in commands.splitlines() if line.strip() and line.split()[0] != "help"]


def test_no_help_text_points_outside_the_repository(qcar_bin):
    subcommands = _subcommands()
    assert {"simulate", "spectra", "diagnose", "study-report"} <= set(subcommands)
    for args in [[], *([c] for c in subcommands)]:
        text = subprocess.run([str(qcar_bin), *args, "--help"], capture_output=True, text=True,
                              check=True).stdout
        assert not OUTSIDE.search(text), f"qcar {' '.join(args)} --help: {OUTSIDE.search(text)[0]}"


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_the_fmu_documentation_points_inside_the_fmu_or_the_repository(version):
    with zipfile.ZipFile(FMU_PATHS[version]) as z:
        texts = {n: z.read(n).decode() for n in z.namelist()
                 if n.startswith("documentation/") or n == "modelDescription.xml"}
    assert "documentation/index.html" in texts
    for name, text in texts.items():
        assert not OUTSIDE.search(text), f"{name}: {OUTSIDE.search(text)[0]}"
