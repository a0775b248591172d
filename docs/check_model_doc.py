#!/usr/bin/env python3
"""Checks the parameter table of docs/MODEL.md against the code's defaults.

Runs `clutch-sim params --format toml` (default: target/release/clutch-sim under the repository
root; or the path given as the only argument, or $CLUTCH_SIM; `--toml FILE` reads a saved
output instead) and checks that

- every field of every section appears exactly once in the table between the
  `<!-- params:begin -->` and `<!-- params:end -->` markers, with the same default (numbers to a
  relative 1e-9; lists element by element; tables `x`/`y` either inline in the row or in a
  `<!-- table-defaults: ... -->` points table);
- the table has no row for a field the code does not have;
- every row has a unit and a provenance code (S, L, R, P or –).

Exit 0 if all hold, 1 with a list of the differences otherwise, 2 if the binary cannot be run
or the document cannot be read. Standard library only (Python 3.11+: tomllib).
"""

import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "MODEL.md"
PROVENANCE = {"S", "L", "R", "P", "–", "-"}
REL_TOL = 1e-9

CELL_SPLIT = re.compile(r"(?<!\\)\|")
TICKS = re.compile(r"`([^`]*)`")
TABLE_DEFAULTS = re.compile(r"<!--\s*table-defaults:\s*([^;]+);\s*x-scale\s+(\S+)\s*-->")


def fail(message: str):
    """Exit 2: the check could not run."""
    print(f"check_model_doc: {message}", file=sys.stderr)
    sys.exit(2)


def code_defaults(binary: str, saved: str | None) -> dict:
    """`{(section, field): value}` of the defaults printed by clutch-sim (or saved from it)."""
    if saved is not None:
        try:
            out = Path(saved).read_text(encoding="utf-8")
        except OSError as e:
            fail(f"cannot read {saved}: {e}")
    else:
        try:
            out = subprocess.run(
                [binary, "params", "--format", "toml"],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
        except (OSError, subprocess.CalledProcessError) as e:
            fail(
                f"cannot run `{binary} params --format toml`: {e}\n"
                "build it first: cargo build --release --bin clutch-sim"
            )
    fields = {}

    def walk(section: str, body: dict):
        for name, value in body.items():
            if isinstance(value, dict) and value.keys() != {"x", "y"}:
                # A nested section (`[a.b]`); an `x`/`y` pair is a table-valued field.
                walk(f"{section}.{name}" if section else name, value)
            else:
                fields[(section, name)] = value

    walk("", tomllib.loads(out))
    return fields


def cells(line: str) -> list[str]:
    """The cells of a Markdown table row (`\\|` is a literal bar inside a cell)."""
    parts = CELL_SPLIT.split(line.strip())
    return [p.strip() for p in parts[1:-1]]


def is_separator(row: list[str]) -> bool:
    return all(re.fullmatch(r":?-+:?", c) for c in row)


def unticked(cell: str) -> str:
    return cell.strip().strip("`").strip()


def parse_literal(text: str):
    return tomllib.loads(f"v = {text}")["v"]


def doc_rows(text: str, problems: list[str]) -> dict:
    """`{(section, field): {column: cell}}` of the parameter table."""
    try:
        body = text.split("<!-- params:begin -->", 1)[1].split("<!-- params:end -->", 1)[0]
    except IndexError:
        fail("docs/MODEL.md has no <!-- params:begin/end --> markers")
    header, rows = None, {}
    for line in body.splitlines():
        if not line.lstrip().startswith("|"):
            continue
        row = cells(line)
        if header is None:
            header = [c.lower() for c in row]
            for need in ("section", "field", "unit", "default", "prov."):
                if need not in header:
                    fail(f"the parameter table has no `{need}` column")
            continue
        if is_separator(row):
            continue
        if len(row) != len(header):
            problems.append(f"malformed row ({len(row)} cells, header has {len(header)}): {line}")
            continue
        entry = dict(zip(header, row))
        key = (unticked(entry["section"]), unticked(entry["field"]))
        if key in rows:
            problems.append(f"{key[0]}.{key[1]}: documented twice")
        rows[key] = entry
    return rows


def points_tables(text: str, problems: list[str]) -> dict:
    """`{"section.field": {"x": [...], "y": [...]}}` from the table-defaults blocks."""
    tables = {}
    lines = text.splitlines()
    for k, line in enumerate(lines):
        m = TABLE_DEFAULTS.search(line)
        if not m:
            continue
        paths = m.group(1).split()
        scale = float(m.group(2))
        xs, ys = [], [[] for _ in paths]
        # The table directly below the marker: stop at the first non-table line.
        for l in lines[k + 1 :]:
            if not l.lstrip().startswith("|"):
                break
            row = cells(l)
            if is_separator(row) or not re.fullmatch(r"-?[0-9.eE+-]+", row[0]):
                continue
            if len(row) != len(paths) + 1:
                problems.append(f"table-defaults {paths}: row with {len(row)} cells: {l}")
                continue
            xs.append(float(row[0]) * scale)
            for y, c in zip(ys, row[1:]):
                y.append(float(c))
        for path, y in zip(paths, ys):
            tables[path] = {"x": xs, "y": y}
    return tables


def same(a, b) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=0.0)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b


def difference(doc, code, where: str = "") -> str:
    """Where `doc` and `code` first differ: `.y[9]: documented 1859.3, code 1859.375`."""
    if isinstance(doc, dict) and isinstance(code, dict):
        if doc.keys() != code.keys():
            return f"{where}: documented keys {sorted(doc)}, code keys {sorted(code)}"
        return next(difference(doc[k], code[k], f"{where}.{k}") for k in doc if not same(doc[k], code[k]))
    if isinstance(doc, list) and isinstance(code, list):
        if len(doc) != len(code):
            return f"{where}: {len(doc)} entries documented, {len(code)} in the code"
        return next(
            difference(a, b, f"{where}[{i}]") for i, (a, b) in enumerate(zip(doc, code)) if not same(a, b)
        )
    return f"{where}: documented {doc!r}, code {code!r}"


def documented_default(path: str, value, cell: str, tables: dict):
    """The default the row documents, parsed to compare with `value`; raises ValueError."""
    literals = TICKS.findall(cell)
    if isinstance(value, dict):
        inline = {}
        for lit in literals:
            m = re.fullmatch(r"\s*(\w+)\s*=\s*(.+)", lit)
            if m:
                inline[m.group(1)] = parse_literal(m.group(2))
        if inline:
            return inline
        if path in tables:
            return tables[path]
        raise ValueError("no inline `x = [...]`, `y = [...]` and no table-defaults block")
    if not literals:
        raise ValueError(f"default cell has no `literal`: {cell!r}")
    return parse_literal(literals[0])


def main() -> int:
    args = sys.argv[1:]
    saved = None
    if len(args) == 2 and args[0] == "--toml":
        saved, args = args[1], []
    if len(args) > 1 or (args and args[0].startswith("-")):
        fail("usage: check_model_doc.py [CLUTCH_SIM_BINARY | --toml SAVED_PARAMS.toml]")
    binary = args[0] if args else os.environ.get("CLUTCH_SIM", str(ROOT / "target" / "release" / "clutch-sim"))
    source = saved or f"{binary} params"
    try:
        text = DOC.read_text(encoding="utf-8")
    except OSError as e:
        fail(f"cannot read {DOC}: {e}")
    problems: list[str] = []
    code = code_defaults(binary, saved)
    rows = doc_rows(text, problems)
    tables = points_tables(text, problems)

    for (section, field), value in code.items():
        path = f"{section}.{field}"
        row = rows.get((section, field))
        if row is None:
            problems.append(f"{path}: not in the table (code default {value!r})")
            continue
        try:
            doc = documented_default(path, value, row["default"], tables)
        except (ValueError, tomllib.TOMLDecodeError) as e:
            problems.append(f"{path}: cannot read the documented default: {e}")
            continue
        if not same(value, doc):
            problems.append(f"{path}{difference(doc, value)}")
    for section, field in rows:
        if (section, field) not in code:
            problems.append(f"{section}.{field}: documented, but the code has no such field")
    for (section, field), row in rows.items():
        if not row["unit"].strip():
            problems.append(f"{section}.{field}: no unit")
        if row["prov."].strip() not in PROVENANCE:
            problems.append(
                f"{section}.{field}: provenance {row['prov.']!r} is not one of S, L, R, P, –"
            )

    if problems:
        print(f"docs/MODEL.md parameter table disagrees with `{source}`:")
        for p in problems:
            print(f"  - {p}")
        return 1
    print(f"docs/MODEL.md: all {len(code)} parameters documented with the code's defaults")
    return 0


if __name__ == "__main__":
    sys.exit(main())
