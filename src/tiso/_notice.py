"""What a user is told on stderr while tiso works: a note for work that
turns out to take more than a second, and progress bars."""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any


class Note:
    """Whether the note was said (`said`), for the block that it covers."""

    said: bool = False


@contextlib.contextmanager
def said_if_slow(doing: str, done: str, after: float = 1.0) -> Iterator[Note]:
    """Say "tiso: `doing`..." on stderr once the block has run `after`
    seconds, and then, when it ends, "tiso: `done` (N s)"; nothing where it
    ends sooner (or raises). Once said, the note is never taken back, and
    nothing is said after the block has ended."""
    note = Note()
    lock = threading.Lock()
    ended = False

    def say() -> None:
        with lock:
            if not ended:
                print(f"tiso: {doing}...", file=sys.stderr, flush=True)
                note.said = True

    timer = threading.Timer(after, say)
    timer.daemon = True
    t0 = time.perf_counter()
    timer.start()
    try:
        yield note
    finally:
        with lock:
            ended = True
        timer.cancel()
    if note.said:
        took = time.perf_counter() - t0
        print(f"tiso: {done} ({took:.0f} s)", file=sys.stderr, flush=True)


def progress_bar(total: int, progress: bool | None) -> Any:
    """A progress bar on stderr (tqdm) for `total` poses, or None: with
    `progress` True always, None only where stderr is a terminal and the
    work lasts more than about a second, False never."""
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm import tqdm  # (an import of 0.1 s: only for a bar that shows)

    # delay: a bar appears only for runs longer than about a second
    return tqdm(total=total, unit="pose", delay=0.0 if progress else 1.0, leave=False)
