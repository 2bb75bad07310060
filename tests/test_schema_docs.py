"""The keyword, observation and info tables of `docs/environment.md` (and the agents' keyword
tables of `docs/agents.md`) are generated from the
Rust core's schemas (`fishenv.config_keys()`, `_core.observation_entries()` with the space's
bounds, `fishenv.info_columns()`), so they cannot drift; the env docstring's observation table
is checked against the same layout and bounds.

Regenerate them after changing a keyword or a column:
`python tests/test_schema_docs.py --regenerate`.
"""

from __future__ import annotations

import math
import pathlib
import re
import sys

import gymnasium as gym

import fishenv
from fishenv import _core

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"
PAGE = DOCS / "environment.md"
AGENTS_PAGE = DOCS / "agents.md"


def _number(x: float) -> str:
    if math.isinf(x):
        return "∞"
    if float(x).is_integer() and abs(x) < 1e9:
        return str(int(x))
    return f"{x:g}"


def _range(spec: dict) -> str:
    if "low" not in spec:
        return ", ".join(f'"{c}"' for c in spec.get("choices", [])) or "–"
    open_, close = "[" if spec["low_inclusive"] else "(", "]" if spec["high_inclusive"] else ")"
    return f"{open_}{_number(spec['low'])}, {_number(spec['high'])}{close}"


def _default(value) -> str:
    if value is None:
        return "None"
    if isinstance(value, list) and len(value) > 4:
        return f"{len(value)} rows"
    return f"`{value}`".replace("|", "\\|")


def keyword_table(keys: dict | None = None) -> str:
    keys = fishenv.config_keys() if keys is None else keys
    lines = [
        "| keyword | kind | unit | allowed | default | what it sets |",
        "|---|---|---|---|---|---|",
    ]
    for name, spec in keys.items():
        unit = spec["unit"] or "–"
        doc = spec["doc"].replace("|", "\\|")
        lines.append(
            f"| `{name}` | {spec['kind']} | {unit} | {_range(spec)} | "
            f"{_default(spec['default'])} | {doc} |"
        )
    return "\n".join(lines)


def info_table() -> str:
    lines = ["| key | dtype | per step | unit | what it is |", "|---|---|---|---|---|"]
    for c in fishenv.info_columns():
        width = {
            "one": "one",
            "per_obstacle": "one per obstacle slot",
            "per_moving_obstacle": "(x, y) per obstacle slot, moving obstacles only",
        }[c["width"]]
        doc = c["doc"].replace("|", "\\|")
        lines.append(f"| `{c['name']}` | {c['dtype']} | {width} | {c['unit'] or '–'} | {doc} |")
    return "\n".join(lines)


def _bound(low: float, high: float) -> str:
    if low == -high:
        return f"±{_number(high)}"
    return f"[{_number(low)}, {_number(high)}]"


def _indices(entry: dict) -> str:
    first, last = entry["first"], entry["first"] + entry["len"] - 1
    if first == last:
        return str(first)
    return f"{first}, {last}" if last == first + 1 else f"{first}–{last}"


def _entry_bounds(entry: dict, low, high) -> list[str]:
    """The distinct bounds of a block's entries, in order of first appearance."""
    span = range(entry["first"], entry["first"] + entry["len"])
    return list(dict.fromkeys(_bound(float(low[i]), float(high[i])) for i in span))


def observation_table() -> str:
    space = gym.make("fishenv/Track-v0").observation_space
    lines = ["| index | content | unit | bound |", "|---|---|---|---|"]
    for e in _core.observation_entries():
        bounds = ", ".join(_entry_bounds(e, space.low, space.high))
        lines.append(f"| {_indices(e)} | {e['content']} | {e['unit']} | {bounds} |")
    return "\n".join(lines)


def id_table() -> str:
    """The registered ids, from the core's preset registry (one entry per id)."""
    lines = [
        "| id | reference | start ζ = [u v ψ X Y] | dt | obstacles (x, y, r) m |",
        "|---|---|---|---|---|",
    ]
    for p in _core.presets():
        lines.append(
            f"| `{p['id']}` | {p['reference']} | {p['start']} | {_number(p['dt'])} s | "
            f"{p['obstacles']} |"
        )
    return "\n".join(lines)


def current_kinds_table() -> str:
    """The current kinds, from the core's registry (`rust/src/water/current.rs`)."""
    lines = ["| `kind` | parameters | field |", "|---|---|---|"]
    for k in _core.current_kinds():
        params = ", ".join(
            f"`{p['name']}`{' [x, y]' if p['len'] == 2 else ''} {p['unit']} "
            f"in [{_number(p['low'])}, {_number(p['high'])}]"
            for p in k["params"]
        )
        lines.append(f"| `{k['kind']}` | {params} | {k['doc']} |")
    return "\n".join(lines)


TABLES = {
    "ids": id_table,
    "current-kinds": current_kinds_table,
    "keywords": keyword_table,
    "observation": observation_table,
    "info": info_table,
}


def agent_keyword_tables() -> str:
    """A heading and a keyword table per registered agent kind (the Rust registry), so a new
    agent's keywords are documented with no edit of the page."""
    sections = [
        f"### {k['class']} (`{k['kind']}`)\n\n{keyword_table(_core.agent_keys(k['kind']))}"
        for k in _core.agent_kinds()
    ]
    return "\n\n".join(sections)


AGENT_TABLES = {"agent-keywords": agent_keyword_tables}


def _block(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- {name}:begin -->\n)(.*?)(\n<!-- {name}:end -->)", re.S)


def rendered(text: str, tables: dict = TABLES) -> str:
    """`text` with every marked table replaced by its generated version."""
    for name, table in tables.items():
        text, count = _block(name).subn(lambda m, t=table: m[1] + t() + m[3], text)
        assert count == 1, f"the page needs exactly one {name} block"
    return text


PAGES = {PAGE: TABLES, AGENTS_PAGE: AGENT_TABLES}


def test_docs_tables_match_the_schema():
    for page, tables in PAGES.items():
        text = page.read_text(encoding="utf-8")
        assert text == rendered(text, tables), (
            f"{page.name}'s tables differ from the schema; run "
            "`python tests/test_schema_docs.py --regenerate`"
        )


def test_env_docstring_observation_table_has_the_layout():
    """The Gymnasium-style spec in `FishEnv`'s docstring lists every block at its indices
    with its bounds."""
    space = gym.make("fishenv/Track-v0").observation_space
    doc = fishenv.FishEnv.__doc__
    cells = [
        [cell.strip() for cell in line.strip().split("|")[1:-1]]
        for line in doc.splitlines()
        if line.strip().startswith("| ")
    ]
    assert f"`Box(low, high, ({space.shape[0]},), float32)`" in doc
    bounds: dict[str, str] = {}
    index = ""
    for row in cells:
        # A row with an empty index cell continues the one above it.
        index = row[0] or index
        bounds[index] = f"{bounds.get(index, '')} {row[3]}"
    for e in _core.observation_entries():
        assert _indices(e) in bounds, f"no docstring row for indices {_indices(e)}"
        for b in _entry_bounds(e, space.low, space.high):
            assert b in bounds[_indices(e)], (_indices(e), b, bounds[_indices(e)])


if __name__ == "__main__" and sys.argv[1:] == ["--regenerate"]:
    for page, tables in PAGES.items():
        page.write_text(rendered(page.read_text(encoding="utf-8"), tables), encoding="utf-8")
        print(f"regenerated the tables of {page}")
