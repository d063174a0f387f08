"""The paper's reported numbers and, derived from them, each table's layout.

The 149 numbers ship as package data (`mrbench/paper/tables.csv`, transcribed from the paper)
and are never typed into code. A table's layout (its blocks, rows and columns, in the paper's
order) is read off the same file, so the report cannot drift from the paper's shapes.
"""
from __future__ import annotations

import functools
import io
from dataclasses import dataclass
from importlib import resources

import pandas as pd

AXIS_LABELS = {
    "labeled_pct": "labeled (%)",
    "force_temperature_seconds": "force/temperature window (s)",
    "contact_mic_seconds": "microphone window (s)",
    "unlabeled_per_class": "unlabeled per material",
}
AXIS_PARAM = {  # which resolved-config param gives a run's position on each axis
    "labeled_pct": "labeled_pct",
    "force_temperature_seconds": "ft_seconds",
    "contact_mic_seconds": "mic_seconds",
    "unlabeled_per_class": "unlabeled_per_class",
}
PROTOCOL_LABELS = {"kfold6": "stratified 6-fold CV", "loo": "leave-one-object-out"}
PART_LABELS = {"force": "force", "temperature": "temperature", "contact_mic": "microphone"}


def value_key(value) -> str:
    """Canonical text of an axis value ('4', '0.5', '960'): runs log '4.0' or '4', the paper '4'."""
    try:
        return f"{float(value):g}"
    except (TypeError, ValueError):
        return str(value)


def modality_label(name: str) -> str:
    """'force_temperature_contact_mic' -> 'force + temperature + microphone'."""
    parts, rest = [], name
    while rest:
        for key in sorted(PART_LABELS, key=len, reverse=True):
            if rest.startswith(key):
                parts.append(PART_LABELS[key])
                rest = rest[len(key):].lstrip("_")
                break
        else:
            return name.replace("_", " + ")
    return " + ".join(parts)


def model_label(name: str) -> str:
    return name.upper() if len(name) <= 3 else name.replace("_", " ")


@functools.lru_cache(maxsize=1)
def _paper_text() -> str:
    return resources.files("mrbench").joinpath("paper/tables.csv").read_text(encoding="utf-8")


def load_paper() -> pd.DataFrame:
    """The paper's numbers: table, model, protocol, modality, axis, value (canonical text), accuracy (%)."""
    df = pd.read_csv(io.StringIO(_paper_text()), dtype={"value": str})
    df["value"] = df["value"].map(value_key)
    return df


@dataclass(frozen=True)
class Block:
    """One axis of a table: its rows (model, protocol, modality) and columns (axis values)."""

    axis: str
    rows: tuple[tuple[str, str, str], ...]
    columns: tuple[str, ...]


@dataclass(frozen=True)
class Layout:
    """A paper table: number, blocks (table 5 has two: force/temperature and microphone windows)."""

    table: int
    blocks: tuple[Block, ...]

    @property
    def models(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(r[0] for b in self.blocks for r in b.rows))

    @property
    def protocols(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(r[1] for b in self.blocks for r in b.rows))

    def block_for(self, modality: str, axis: str | None = None) -> Block:
        """The block a run of `modality` belongs to (extra models go where their modality is)."""
        for b in self.blocks:
            if any(r[2] == modality for r in b.rows):
                return b
        for b in self.blocks:
            if b.axis == axis:
                return b
        return self.blocks[0]

    def title(self) -> str:
        models = ", ".join(model_label(m) for m in self.models)
        protocols = ", ".join(PROTOCOL_LABELS.get(p, p) for p in self.protocols)
        axes = " and ".join(AXIS_LABELS.get(b.axis, b.axis) for b in self.blocks)
        return f"Table {self.table}: {models}, {protocols}; accuracy (%) by {axes}"


def layouts(paper: pd.DataFrame | None = None) -> dict[int, Layout]:
    """Every table's layout in the paper's own row and column order."""
    paper = load_paper() if paper is None else paper
    out = {}
    for table, t in paper.groupby("table", sort=True):
        blocks = []
        for axis in dict.fromkeys(t["axis"]):
            a = t[t["axis"] == axis]
            rows = tuple(dict.fromkeys(zip(a["model"], a["protocol"], a["modality"])))
            blocks.append(Block(axis, rows, tuple(dict.fromkeys(a["value"]))))
        out[int(table)] = Layout(int(table), tuple(blocks))
    return out


def modality_short(name: str) -> str:
    """'force_temperature_contact_mic' -> 'F+T+M' (figure labels)."""
    return "+".join(p[0].upper() for p in modality_label(name).split(" + "))
