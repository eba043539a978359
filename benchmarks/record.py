"""Where the side benchmarks (passive, sweeps, sweep_infeasible) write."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def out_folder(out: str) -> Path:
    """The folder `out`, made now (with its parents): a benchmark checks
    where it will write before it spends minutes measuring."""
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SystemExit(f"--out {out!r}: cannot make that folder ({err})") from err
    if not os.access(folder, os.W_OK):
        raise SystemExit(f"--out {out!r}: this user cannot write there")
    return folder


def write_record(out: Path, stem: str, text: str, record: dict[str, Any]) -> None:
    """A benchmark's table (out/STEM.md) and its numbers (out/STEM.json)."""
    (out / f"{stem}.md").write_text(text)
    (out / f"{stem}.json").write_text(json.dumps(record, indent=1) + "\n")
