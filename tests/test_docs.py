"""The docstring examples of the public modules (and of the harness's policy protocol) run as
doctests; the Gymnasium sections of the env docstring; the docs pages the README links."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

import baselines.harness.policies
import fishenv
import fishenv.agents
import fishenv.envs
import fishenv.vector


@pytest.mark.parametrize(
    ("module", "at_least"),
    [
        (fishenv, 4),
        (fishenv.envs, 6),
        (fishenv.agents, 7),
        (fishenv.vector, 5),
        (baselines.harness.policies, 5),
    ],
    ids=["fishenv", "fishenv.envs", "fishenv.agents", "fishenv.vector", "policies"],
)
def test_doctests(module, at_least):
    result = doctest.testmod(module, verbose=False, report=True, raise_on_error=False)
    assert result.failed == 0
    assert result.attempted >= at_least >= 1


def test_class_docstring_has_the_gymnasium_sections():
    doc = fishenv.FishEnv.__doc__
    sections = [
        "## Description",
        "## Action Space",
        "## Observation Space",
        "## Rewards",
        "## Starting State",
        "## Episode End",
        "## Arguments",
        "## Version History",
    ]
    positions = [doc.index(section) for section in sections]
    assert positions == sorted(positions)
    examples = doctest.DocTestFinder().find(fishenv.envs.FishEnv, "FishEnv")
    assert sum(len(t.examples) for t in examples) >= 5


ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = ["environment", "agents", "results", "performance", "learned-policies", "guarantees"]


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def test_the_readme_is_one_page_linking_every_docs_page():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    for page in PAGES:
        assert f"(docs/{page}.md)" in text, page


def test_relative_links_and_anchors_resolve():
    for source in [README, ROOT / "ARCHITECTURE.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)\s]+)\)", source.read_text()):
            if "://" in target:
                continue
            path, _, anchor = target.partition("#")
            file = (source.parent / path).resolve() if path else source
            assert file.exists(), f"{source.name}: {target}"
            if anchor:
                headings = re.findall(r"^#+ (.+)$", file.read_text(), flags=re.MULTILINE)
                assert anchor in {_anchor(h) for h in headings}, f"{source.name}: {target}"


def test_environment_page_keeps_the_generated_tables_places():
    text = (ROOT / "docs" / "environment.md").read_text()
    for name in ("keywords", "info"):
        begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
        assert text.count(begin) == text.count(end) == 1, name
        assert text.index(begin) < text.index(end), name


def _sh_blocks(text: str) -> list[str]:
    return re.findall(r"```sh\n(.*?)```", text, flags=re.DOTALL)


def test_ci_runs_the_readmes_test_command_verbatim():
    test_command = next(b for b in _sh_blocks(README.read_text()) if "pytest" in b).strip()
    assert test_command in (ROOT / ".ci" / "run").read_text().splitlines()
    main_job = _sh_blocks(README.read_text())[0].strip()
    assert main_job.endswith("python -m baselines.evaluate")


def test_the_readmes_python_examples_run(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)
    assert len(blocks) >= 3
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - our own README
    assert namespace["episode"]["end_reason"] == "goal"
    assert namespace["obs"].shape in ((29,), (1024, 29))
