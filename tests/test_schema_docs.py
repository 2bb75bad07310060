"""The keyword and info tables of `docs/environment.md` are generated from the Rust core's
schemas (`fishenv.config_keys()`, `fishenv.info_columns()`), so they cannot drift.

Regenerate them after changing a keyword or a column:
`python tests/test_schema_docs.py --regenerate`.
"""

from __future__ import annotations

import math
import pathlib
import re
import sys

import fishenv

PAGE = pathlib.Path(__file__).resolve().parents[1] / "docs" / "environment.md"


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


def keyword_table() -> str:
    lines = [
        "| keyword | kind | unit | allowed | default | what it sets |",
        "|---|---|---|---|---|---|",
    ]
    for name, spec in fishenv.config_keys().items():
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
        width = "one per obstacle slot" if c["width"] == "per_obstacle" else "one"
        doc = c["doc"].replace("|", "\\|")
        lines.append(f"| `{c['name']}` | {c['dtype']} | {width} | {c['unit'] or '–'} | {doc} |")
    return "\n".join(lines)


TABLES = {"keywords": keyword_table, "info": info_table}


def _block(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- {name}:begin -->\n)(.*?)(\n<!-- {name}:end -->)", re.S)


def rendered(text: str) -> str:
    """`text` with every marked table replaced by its generated version."""
    for name, table in TABLES.items():
        text, count = _block(name).subn(lambda m, t=table: m[1] + t() + m[3], text)
        assert count == 1, f"docs/environment.md needs exactly one {name} block"
    return text


def test_environment_page_tables_match_the_schema():
    text = PAGE.read_text(encoding="utf-8")
    assert text == rendered(text), (
        "docs/environment.md's tables differ from the schema; run "
        "`python tests/test_schema_docs.py --regenerate`"
    )


if __name__ == "__main__" and sys.argv[1:] == ["--regenerate"]:
    PAGE.write_text(rendered(PAGE.read_text(encoding="utf-8")), encoding="utf-8")
    print(f"regenerated the tables of {PAGE}")
