"""The config reference (``docs/config.md``), generated from the config dataclasses.

Every key of every section: its TOML type, unit, default, allowed range and one line of
meaning. Types and defaults come from the dataclass fields, meanings and units from their
numpydoc ``Attributes`` sections, and ranges from the dataclasses' own checks, probed by
bisection with every other key at its default (so the reference cannot drift from what
the checks accept). Regenerate with::

    python -m latcosim.config.reference            # writes docs/config.md
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
import typing
from pathlib import Path

from latcosim.config.run_config import Config

DOCUMENT = Path(__file__).resolve().parents[2] / "docs" / "config.md"
"""Where the reference lives in the repository."""

REGENERATE = "python -m latcosim.config.reference"
"""The command that rewrites :data:`DOCUMENT`."""

PROBE_LIMIT = 1e15
"""Values beyond +-this count as unbounded when probing a range."""


def _choices() -> dict[str, tuple[str, ...]]:
    """Allowed values of the string keys that take one of a list."""
    from latcosim.config.run_config import CAR_FOLLOWING
    from latcosim.controllers.gains import OUTPUTS
    from latcosim.controllers.registry import STRATEGIES

    return {"controller.strategy": tuple(STRATEGIES), "controller.output": OUTPUTS,
            "platoon.car_following": CAR_FOLLOWING,
            "platoon.source": ("insert", "type", "ids"),
            "platoons.strategy": ("",) + tuple(STRATEGIES),
            "traffic.lane": ("random", "best", "free", "an index")}


def attribute_docs(cls) -> dict[str, str]:
    """Description of each attribute in the numpydoc ``Attributes`` section of ``cls``
    (``a, b : float`` documents both)."""
    doc = cls.__doc__ or ""
    lines = doc.splitlines()
    out: dict[str, str] = {}
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "Attributes")
    except StopIteration:
        return out
    names: list[str] = []
    for line in lines[start + 2:]:
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip())
        if indent <= 4 and " : " in line or (indent <= 4 and line.strip().endswith(":")):
            names = [n.strip() for n in line.split(" : ")[0].split(",")]
            for n in names:
                out[n] = ""
        elif indent <= 4:
            break
        else:
            for n in names:
                out[n] = (out[n] + " " + line.strip()).strip()
    return out


_SENTENCE_END = re.compile(r"(?<!C\.G)(?<!e\.g)(?<!i\.e)(?<!vs)\.(\s+(?=[A-Z(`])|$)")


def first_sentence(text: str) -> str:
    """The first sentence of a description, without reST markup, escaped for a table."""
    text = re.sub(r"``([^`]*)``", r"`\1`", text)
    text = re.sub(r":\w+:`~?([^`]*)`", r"`\1`", text)
    match = _SENTENCE_END.search(text)
    sentence = text[:match.start() + 1] if match else text
    return sentence.replace("|", "\\|").strip()


def unit_of(text: str) -> str:
    """The units in ``[...]`` of a description ('-' without one; several for a list)."""
    text = re.sub(r"`[^`]*`", "", text)
    units = []
    for inner in re.findall(r"\[([^\[\]]*)\]", text):
        unit = inner.split(",")[0].strip()
        if (re.fullmatch(r"[A-Za-z/^0-9 .\-]+", unit) and len(unit) <= 16
                and not unit[0].isdigit() and unit not in units):
            units.append(unit)
    return ", ".join(units) if units else "-"


def type_name(hint) -> str:
    """TOML type of an annotation."""
    origin = typing.get_origin(hint)
    if origin is tuple:
        item = typing.get_args(hint)[0]
        return f"list of {type_name(item)}" if not dataclasses.is_dataclass(item) else "tables"
    if origin is not None and type(None) in typing.get_args(hint):
        inner = [a for a in typing.get_args(hint) if a is not type(None)]
        return f"{' or '.join(type_name(a) for a in inner)} (optional)"
    if origin is not None and origin is not tuple and typing.get_args(hint):
        return " or ".join(type_name(a) for a in typing.get_args(hint))
    if dataclasses.is_dataclass(hint):
        return "table"
    return {float: "float", int: "integer", bool: "boolean", str: "string"}.get(hint, str(hint))


def _accepts(cls, name: str, value) -> bool:
    try:
        cls(**{name: value})
    except (ValueError, TypeError, ArithmeticError):
        return False
    except Exception as exc:  # a LatcosimError subclass raised by a check
        from latcosim.exceptions import LatcosimError

        if isinstance(exc, LatcosimError):
            return False
        raise
    return True


def _bound(cls, name: str, inside, outside, integer: bool):
    """Boundary between an accepted ``inside`` and a rejected ``outside`` value."""
    for _ in range(200):
        if integer and abs(outside - inside) <= 1:
            return inside
        middle = (inside + outside) // 2 if integer else (inside + outside) / 2.0
        if middle in (inside, outside):
            break
        if _accepts(cls, name, middle):
            inside = middle
        else:
            outside = middle
    return inside if integer else outside


def _pretty(value: float) -> float:
    if abs(value) < 1e-12:
        return 0.0
    return float(f"{value:.10g}")


def _number(value) -> str:
    if isinstance(value, int):
        return str(value)
    return f"{value:g}"


def probe_range(cls, name: str, hint, default) -> str:
    """Allowed values of a numeric key, probed on ``cls``'s checks (others at defaults)."""
    inner = hint
    if typing.get_origin(hint) is not None and type(None) in typing.get_args(hint):
        inner = next(a for a in typing.get_args(hint) if a is not type(None))
    if typing.get_origin(hint) is not None and set(typing.get_args(hint)) == {float, bool}:
        inner = float
    if inner not in (int, float):
        return ""
    integer = inner is int
    start = default if default is not None else (0 if integer else 0.0)
    if not _accepts(cls, name, start):
        candidates = [1, 10, 100, 1000] if integer else [1.0, 0.5, 10.0, 1000.0, -1.0]
        start = next((c for c in candidates if _accepts(cls, name, c)), None)
        if start is None:
            return "see meaning"
    far = int(PROBE_LIMIT) if integer else PROBE_LIMIT
    parts = []
    for direction in (-1, 1):
        outside = direction * far
        if _accepts(cls, name, outside):
            parts.append(None)
            continue
        edge = _bound(cls, name, start, outside, integer)
        parts.append(edge if integer else _pretty(edge))
    low, high = parts
    if low is not None and low == high:
        return "see meaning"           # fixed by another key's default (e.g. needs a route)
    if integer:
        if low is None and high is None:
            return "any"
        if high is None:
            return f">= {low}"
        if low is None:
            return f"<= {high}"
        return f"{low} .. {high}"
    if low is None and high is None:
        return "any"
    left = "" if low is None else ("[" if _accepts(cls, name, low) else "(") + _number(low)
    right = "" if high is None else _number(high) + ("]" if _accepts(cls, name, high) else ")")
    if low is None:
        return f"<= {_number(high)}" if right.endswith("]") else f"< {_number(high)}"
    if high is None:
        return f">= {_number(low)}" if left.startswith("[") else f"> {_number(low)}"
    return f"{left}, {right}"


def _default_text(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, tuple):
        if not value:
            return "`[]`"
        return "`[" + ", ".join(_default_text(v).strip("`") for v in value) + "]`"
    return f"`{_number(value)}`"


def rows(cls, prefix: str) -> list[dict]:
    """One row per key of dataclass ``cls``, keys named ``prefix.key``."""
    docs = attribute_docs(cls)
    hints = typing.get_type_hints(cls)
    choices = _choices()
    out = []
    for f in dataclasses.fields(cls):
        default = (f.default if f.default is not dataclasses.MISSING else
                   f.default_factory() if f.default_factory is not dataclasses.MISSING
                   else None)
        key = f"{prefix}.{f.name}"
        text = docs.get(f.name, "")
        hint = hints[f.name]
        allowed = probe_range(cls, f.name, hint, default)
        if key in choices:
            allowed = ", ".join(f'`"{c}"`' if c != "an index" else c for c in choices[key])
        elif hint is bool:
            allowed = "true, false"
        out.append({"key": key, "type": type_name(hint), "unit": unit_of(text),
                    "default": _default_text(default), "range": allowed or "-",
                    "meaning": first_sentence(text) or "(undocumented)"})
        item = typing.get_args(hint)[0] if typing.get_origin(hint) is tuple else None
        if item is None and typing.get_origin(hint) is not None:   # Optional[tuple[...]]
            inner = [a for a in typing.get_args(hint) if a is not type(None)]
            if inner and typing.get_origin(inner[0]) is tuple:
                item = typing.get_args(inner[0])[0]
        if item is not None and dataclasses.is_dataclass(item):
            out += rows(item, f"{key}[]")
    return out


def sections() -> list[tuple[str, str, list[dict]]]:
    """``(heading, explanation, rows)`` for every section of :class:`Config`."""
    hints = typing.get_type_hints(Config)
    out = []
    for f in dataclasses.fields(Config):
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            heading, cls = f"[{f.name}]", hint
        else:
            heading, cls = f"[[{f.name}]]", typing.get_args(hint)[0]
        summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
        out.append((heading, summary, rows(cls, f.name)))
    return out


def render() -> str:
    """The whole reference as Markdown."""
    lines = [
        "# Config reference",
        "",
        "<!-- Generated from the config dataclasses by `" + REGENERATE + "`; do not edit. -->",
        "",
        ("Every key a run config (TOML) can hold. Relative paths resolve against the config "
        "file's folder; `sumo:` paths against the installed SUMO. Any key can be overridden "
        "on the command line with `--set section.key=value` (a TOML value), and "
        "`latcosim config CONFIG [--set ...]` prints the resolved config. An unknown key, a "
        "value of the wrong type or out of range is one line naming it, exit status 2."),
        "",
        ("*Range* is what the checks accept with every other key at its default, probed on "
        "the dataclasses' own checks; constraints between keys (e.g. `platoon.ids` must list "
        "`platoon.vehicles` ids) are in the docstrings of `latcosim/config/run_config.py`. "
        "`[scenario]` is an alias of `[road]`. A `[[name]]` section is an array of tables "
        "(give it any number of times); a `key[]` row is a key of each table of a list."),
        "",
    ]
    for heading, summary, table in sections():
        lines += [f"## {heading}", "", first_sentence(summary), "",
                  "| key | type | unit | default | range | meaning |",
                  "|---|---|---|---|---|---|"]
        for row in table:
            lines.append(f"| `{row['key']}` | {row['type']} | {row['unit']} | "
                         f"{row['default']} | {row['range']} | {row['meaning']} |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Write :data:`DOCUMENT` (or the file given as the only argument)."""
    parser = argparse.ArgumentParser(prog=REGENERATE, description="Write the config "
                                     "reference (every key, type, unit, default, range).")
    parser.add_argument("target", nargs="?", type=Path, default=DOCUMENT,
                        help=f"the Markdown file to write (default: {DOCUMENT})")
    target = parser.parse_args(argv).target
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(render())
    print(f"written {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
