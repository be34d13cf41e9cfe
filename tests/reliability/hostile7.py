"""Round 7 of the hostile-input generator (docs/reliability.md, round 7).

New classes of hostile input, over every command and input format, added to
``hostile.mutations_of`` (``round7_mutations``) and, for every command, the places where its
``--out`` cannot be written (``OUT_PLACES``, target ``hostile.OUT``; ``out_path`` makes
them). Families (``hostile.EXPECT``): ``out`` must be refused with one line naming the
place and leave a previous ``--out`` as it was; ``units`` (positions or times in other units)
refused or warned, never read as metres and seconds.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tests.reliability.hostile import Case, Mutate, Outcome

# --out places nothing can be written to (tests run as root: permissions do not stop it)
OUT_PLACES = (
    "--out under a regular file",
    "--out under /proc",
    "--out in /proc/self",
    "--out a symlink into /proc/self",
    "--out /dev/full (a device)",
    "--out with a 300-byte name",
    "--out holding a folder where an output file goes",
    "--out holding a file where an output folder goes",
)
# a pipeline's work (pedcli run has no --out)
RUN_OUT_PLACES = OUT_PLACES[:6]


def out_path(case: Case, root: Path, valid: Outcome) -> tuple[Path, tuple[str, ...]]:
    """Make the place ``case`` names under ``root`` and return it (what ``--out`` is given)
    with the names one of which the refusal must hold. For ``pedcli run`` the pipeline's
    ``work`` is pointed there (the refusal names the pipeline file)."""
    name = case.mutation
    if name == "--out under a regular file":
        (root / "afile").write_text("a file, not a folder\n")
        out = root / "afile" / "out"
    elif name == "--out under /proc":
        out = Path("/proc/pedcli-hostile/out")
    elif name == "--out in /proc/self":
        out = Path("/proc/self/pedcli-hostile")
    elif name == "--out a symlink into /proc/self":
        out = root / "out"
        out.symlink_to("/proc/self/fdinfo")
    elif name == "--out /dev/full (a device)":
        out = Path("/dev/full")
    elif name == "--out with a 300-byte name":
        out = root / ("o" * 300)
    else:
        out = root / "out"
        files = sorted(k for k in valid.out_files if valid.out_files[k] not in (b"<dir>",
                                                                                b"<link>"))
        for rel in files:
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            (out / rel).write_bytes(valid.out_files[rel])
        if name == "--out holding a folder where an output file goes":
            first = next(k for k in files if not k.startswith("."))
            (out / first).unlink()
            (out / first).mkdir()
            (out / first / "kept.txt").write_text("the user's\n")
        else:
            nested = [k for k in files if "/" in k]
            target = nested[0].split("/")[0] if nested else None
            if target is None:  # no sub-folder among the outputs: one it would write into
                target = files[0]
            else:
                shutil.rmtree(out / target)
            (out / target).unlink(missing_ok=True)
            (out / target).write_text("a file where a folder goes\n")
            if not nested:
                (out / target).unlink()
                (out / target).mkdir()  # then the same as a folder in place of a file
    if case.command == "run":
        pipe = root / "pipeline" / "pipe.yaml"
        text = pipe.read_text()
        pipe.write_text(text.replace(f"work: {root / 'pipeline' / 'work'}",
                                     f"work: {out}", 1))
        return out, ("pipe.yaml",)
    return out, (str(out),)


def round7_mutations(path: Path, fmt: str) -> list[tuple[str, str, Mutate]]:
    """(family, name, mutate) of round 7 for a file of format ``fmt`` (the file mutations
    of round 7 come in its second step; this step: the --out places)."""
    return []
