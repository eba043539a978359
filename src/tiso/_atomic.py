"""Atomic file writes, and the output folder they go into.

The lowest layer of tiso's file writing: robot files (:mod:`tiso.files`),
results (:mod:`tiso.io`), figures, reports and MJCF all write through here,
so that an interrupted run never leaves a half-written file. A run's set of
files in an output folder is published at once (:class:`Publication`, with
the folder's manifest ``tiso-manifest.json``), so that a reader never sees
half of one run beside half of another, and tiso never deletes or
overwrites a file it did not write. It imports nothing of tiso but its
exceptions and version, so any module may use it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from .exceptions import ModelError

__all__ = [
    "MANIFEST",
    "Publication",
    "check_free",
    "check_output_folder",
    "read_manifest",
    "read_published",
    "recover",
    "resolve",
    "tiso_wrote",
    "write_atomic",
    "write_atomic_with",
]


def write_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` to `path` atomically; returns the path."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; use the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_atomic_with(
    path: str | os.PathLike[str], write: Callable[[str], None]
) -> Path:
    """Call ``write(tmp)`` for a temporary file beside `path`, then rename it to `path`.

    For writers that need a file name (numpy, matplotlib, Pillow). The
    temporary name keeps the suffix, the file gets the usual permissions, and
    on any failure the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix
    )
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_folder(out_dir: str | os.PathLike[str]) -> Path:
    """Make `out_dir` (and parents) and check it is a writable folder.

    Raises
    ------
    ModelError
        With a one-line reason, before any work is done.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ModelError(f"output folder {str(out)!r} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ModelError(
            f"cannot create output folder {str(out)!r}: {err.strerror or err}"
        ) from None
    if not os.access(out, os.W_OK):
        raise ModelError(f"output folder {str(out)!r} is not writable")
    return out


# ------------------------------------------------------------ output sets
#: The manifest of an output folder: the files tiso wrote there, with their
#: SHA-256, and (while a run is being published) the renames still to do.
MANIFEST = "tiso-manifest.json"
#: Prefix of a file being written for a run, before it is published.
STAGE_PREFIX = ".tiso-stage-"
_MANIFEST_FORMAT = 1


def _npz_of_tiso(path: Path) -> bool:
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            return "pose_indices.npy" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


#: files whose first bytes say that tiso wrote them (from before manifests)
_MARKS: dict[str, Callable[[bytes], bool]] = {
    ".json": lambda head: b'"tiso_version"' in head,
    ".csv": lambda head: head.startswith(b"pose,status,"),
    ".html": lambda head: b'<meta name="generator" content="tiso">' in head,
    ".npz": lambda head: head.startswith(b"PK"),  # and see _npz_of_tiso
}
#: images that matplotlib or Pillow made (tiso's, beside tiso's results.json)
_IMAGE_MARKS: dict[str, Callable[[bytes], bool]] = {
    ".png": lambda head: b"Matplotlib" in head,
    ".svg": lambda head: b"matplotlib" in head.lower(),
    ".gif": lambda head: head.startswith(b"GIF8"),
}


def _rename(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
    """os.replace (one place, so that tests can interrupt a publication)."""
    os.replace(src, dst)


def sha256_of(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a file's content, in hex."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(out_dir: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The manifest of an output folder, or None where there is none (a
    folder tiso has not written into, or one of a tiso before manifests).

    Raises
    ------
    ModelError
        If there is one that cannot be read.
    """
    import json

    path = Path(out_dir) / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as err:
        raise ModelError(f"cannot read {str(path)!r}: {err}") from None
    if (
        not isinstance(data, dict)
        or data.get("tiso_manifest") != _MANIFEST_FORMAT
        or not isinstance(data.get("files"), dict)
    ):
        raise ModelError(f"{str(path)!r} is not a manifest that this tiso reads")
    data.setdefault("pending", {})
    data.setdefault("stale", {})
    # names of files in this folder only (a manifest must not reach elsewhere)
    names = [*data["files"], *data["pending"], *data["stale"]]
    staged = list(data["pending"].values())
    if not all(_plain_name(n) for n in names) or not all(
        _plain_name(s) and str(s).startswith(STAGE_PREFIX) for s in staged
    ):
        raise ModelError(f"{str(path)!r} names files outside its folder")
    return data


def _plain_name(name: Any) -> bool:
    return (
        isinstance(name, str)
        and name not in ("", ".", "..")
        and Path(name).name == name
        and "/" not in name
        and "\\" not in name
    )


def resolve(out_dir: str | os.PathLike[str], name: str) -> Path:
    """Where a reader finds file `name` of the folder's last published run.

    While a run is being published (or was interrupted while it was), some of
    its files still have their staged names; the manifest says which.
    """
    out = Path(out_dir)
    manifest = read_manifest(out)
    if manifest is not None:
        staged = manifest["pending"].get(name)
        if staged and (out / str(staged)).exists():
            return out / str(staged)
    return out / name


def read_published(out_dir: str | os.PathLike[str], name: str) -> bytes:
    """The bytes of file `name` of the folder's last published run, checked
    against the manifest (a folder without one is read as it is).

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    ModelError
        If the file is not the one tiso published (changed since).
    """
    import hashlib

    out = Path(out_dir)
    manifest = read_manifest(out)
    path = resolve(out, name)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        if path.name == name:
            raise
        data = (out / name).read_bytes()  # renamed into place meanwhile
    if manifest is not None and name in manifest["files"]:
        if hashlib.sha256(data).hexdigest() != manifest["files"][name]:
            raise ModelError(
                f"{str(out / name)!r} is not the file that tiso wrote there (it was"
                f" changed since; {MANIFEST} lists what tiso wrote): run tiso again,"
                f" or delete {MANIFEST} to read the folder as it is"
            )
    return data


def _legacy_results(out: Path) -> bool:
    """Whether the folder holds a results.json of tiso (written before manifests)."""
    return _marked(out / "results.json", _MARKS)


def _marked(path: Path, marks: dict[str, Callable[[bytes], bool]]) -> bool:
    test = marks.get(path.suffix.lower())
    if test is None:
        return False
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return False
    if path.suffix.lower() == ".npz" and marks is _MARKS:
        return bool(test(head)) and _npz_of_tiso(path)
    return bool(test(head))


def tiso_wrote(
    out_dir: str | os.PathLike[str],
    name: str,
    manifest: dict[str, Any] | None = None,
) -> bool:
    """Whether file `name` in the folder is tiso's own, unchanged since: listed
    in the manifest with its content, or (written before tiso kept manifests)
    a results, CSV, NPZ, JSON or HTML file with tiso's marks."""
    out = Path(out_dir)
    path = out / name
    if not path.is_file():
        return False
    if manifest is None:
        manifest = read_manifest(out)
    if manifest is not None and name in manifest["files"]:
        return bool(sha256_of(path) == manifest["files"][name])
    return _marked(path, _MARKS)


def check_free(out_dir: str | os.PathLike[str], names: Iterable[str]) -> None:
    """Refuse, before any work, to write over files that tiso did not write.

    For a folder about to be written into: an interrupted publication there
    is finished first (:func:`recover`), so that its files are tiso's.

    Raises
    ------
    ModelError
        Naming the files in the way.
    """
    out = Path(out_dir)
    if out.is_dir():
        recover(out)
    _refuse_others(out, names)


def _refuse_others(out: Path, names: Iterable[str]) -> None:
    manifest = read_manifest(out)
    legacy = manifest is None and _legacy_results(out)
    blocked = []
    for name in names:
        path = out / name
        if not path.exists():
            continue
        if path.is_dir() or not (
            tiso_wrote(out, name, manifest) or (legacy and _marked(path, _IMAGE_MARKS))
        ):
            blocked.append(name)
    if blocked:
        raise ModelError(
            f"{str(out)!r} holds {', '.join(map(repr, blocked))}, which tiso did"
            f" not write (or which changed since; {MANIFEST} lists what tiso wrote):"
            " move them away or write into another folder"
        )


def recover(out_dir: str | os.PathLike[str]) -> None:
    """Finish a publication that was interrupted after it was committed, and
    remove staged files of one that was interrupted before."""
    out = Path(out_dir)
    manifest = read_manifest(out)
    pending = {} if manifest is None else dict(manifest["pending"])
    stale = {} if manifest is None else dict(manifest["stale"])
    for name, staged in pending.items():
        if (out / staged).exists():
            _rename(out / staged, out / name)
    for name, digest in stale.items():
        path = out / name
        if path.is_file() and sha256_of(path) == digest:
            path.unlink()
    if manifest is not None and (pending or stale):
        manifest["pending"], manifest["stale"] = {}, {}
        _write_manifest(out, manifest)
    leftovers = [*out.glob(f"{STAGE_PREFIX}*"), *out.glob(f".{MANIFEST}.*.tmp")]
    for path in leftovers:  # of a run killed before it published
        if path.is_file():
            path.unlink(missing_ok=True)


def _write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    import json

    write_atomic(out / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")


class Publication:
    """A run's set of files, written beside the folder's old ones and then
    published at once: a reader (through :func:`read_published`) sees either
    the old set or the new one, never a mix, even after a kill.

    Files are staged under hidden names; :meth:`commit` writes the new
    manifest (the moment of publication: it lists the new files and the
    renames still to do), renames the staged files into place, removes
    tiso's own files of the old set that `replaces` names and the new set
    lacks (never a file tiso did not write, nor one changed since), and
    clears the manifest's to-do lists. A publication interrupted before its
    manifest leaves the old set; one interrupted after is finished by the
    next one (:func:`recover`), and readers find its files meanwhile.
    Use it as a context manager: it commits on success and removes its
    staged files on an error.
    """

    def __init__(
        self, out_dir: str | os.PathLike[str], *, replaces: Iterable[str] = ()
    ) -> None:
        import secrets

        self.out = check_output_folder(out_dir)
        recover(self.out)
        self.replaces = tuple(replaces)
        self.token = secrets.token_hex(4)
        self.staged: dict[str, Path] = {}
        self.files: list[Path] = []

    def path(self, name: str) -> Path:
        """The staged path to write file `name` to (its suffix kept)."""
        if name in self.staged:
            raise ModelError(f"{name!r} is written twice in one run")
        p = self.out / f"{STAGE_PREFIX}{self.token}-{name}"
        self.staged[name] = p
        return p

    def write_text(self, name: str, text: str) -> None:
        with open(self.path(name), "w", encoding="utf-8", newline="") as fh:
            fh.write(text)

    def commit(self) -> list[Path]:
        """Publish the staged files; returns their final paths."""
        out = self.out
        try:
            manifest = self._prepare()
            # the moment of publication: from here on readers see the new set
            # (the write is atomic, so a failure in it leaves the old manifest)
            _write_manifest(out, manifest)
        except BaseException:
            self.abort()  # nothing published: the old set stays
            raise
        for name, p in self.staged.items():
            _rename(p, out / name)
        for name, digest in manifest["stale"].items():
            path = out / name
            if path.is_file() and sha256_of(path) == digest:
                path.unlink(missing_ok=True)
        manifest["pending"], manifest["stale"] = {}, {}
        _write_manifest(out, manifest)
        self.files = [out / name for name in self.staged]
        self.staged = {}
        return self.files

    def _prepare(self) -> dict[str, Any]:
        """The manifest that publishes the staged files."""
        from ._version import __version__

        out = self.out
        _refuse_others(out, self.staged)
        manifest = read_manifest(out)
        # a folder of a tiso before manifests: its matplotlib images are tiso's
        legacy = manifest is None and _legacy_results(out)
        old = manifest or {"files": {}}
        mode = 0o666 & ~_umask()
        new_files = {}
        for name, p in self.staged.items():
            os.chmod(p, mode)  # the usual permissions, as write_atomic gives
            new_files[name] = sha256_of(p)
        stale: dict[str, str] = {}
        for name in self.replaces:
            path = out / name
            if name in self.staged or not path.is_file():
                continue
            if name in old["files"]:
                if sha256_of(path) == old["files"][name]:
                    stale[name] = old["files"][name]
            elif _marked(path, _MARKS) or (legacy and _marked(path, _IMAGE_MARKS)):
                stale[name] = sha256_of(path)  # tiso's, from before manifests
        # the old set's other files stay listed; a replaced one changed since
        # tiso wrote it is the user's now, and no longer listed
        replaced = set(self.replaces) | set(new_files)
        kept = {k: v for k, v in old["files"].items() if k not in replaced}
        return {
            "tiso_manifest": _MANIFEST_FORMAT,
            "tiso_version": __version__,
            "files": {**kept, **new_files},
            "pending": {name: p.name for name, p in self.staged.items()},
            "stale": stale,
        }

    def abort(self) -> None:
        """Remove the staged files (the old set stays as it was)."""
        for p in self.staged.values():
            p.unlink(missing_ok=True)
        self.staged = {}

    def __enter__(self) -> Publication:
        return self

    def __exit__(self, kind: Any, value: Any, tb: Any) -> None:
        if kind is None:
            self.commit()  # (which cleans up itself if it fails before publishing)
        else:
            self.abort()
