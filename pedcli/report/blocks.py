"""The report's building blocks: a document of sections of tables, figures and text."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

Cell = str


@dataclass
class Table:
    """A table of formatted cells; ``protocol`` says how its numbers were obtained."""

    title: str
    columns: list[str]
    rows: list[list[Cell]]
    protocol: str = ""
    note: str = ""


@dataclass
class Figure:
    """A PNG figure produced by a stage."""

    title: str
    path: Path
    caption: str
    protocol: str = ""


@dataclass
class Text:
    text: str


Block = Table | Figure | Text


@dataclass
class Section:
    title: str
    blocks: list[Block] = field(default_factory=list)


@dataclass
class Document:
    title: str
    intro: list[str]
    sections: list[Section]

