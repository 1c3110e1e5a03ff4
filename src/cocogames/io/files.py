"""Writing results safely: refuse to clobber a folder, write every file atomically."""

from __future__ import annotations

import json
import os
import tempfile
from datetime import datetime
from pathlib import Path

__all__ = ["OutputExists", "prepare_output_dir", "default_output_dir", "atomic_write",
           "write_text", "write_json", "write_parquet", "save_figure"]


class OutputExists(FileExistsError):
    """The output folder exists and overwriting it was not asked for."""


def default_output_dir(root: str | os.PathLike = "runs") -> Path:
    """``runs/<timestamp>``, unique within the second."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    path = Path(root) / stamp
    i = 1
    while path.exists():
        path = Path(root) / f"{stamp}-{i}"
        i += 1
    return path


def prepare_output_dir(path, force: bool = False) -> Path:
    """Create ``path``; an existing non-empty folder is refused unless ``force``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputExists(f"output path {path} exists and is not a folder")
    if path.exists() and any(path.iterdir()) and not force:
        raise OutputExists(f"output folder {path} already exists; choose another --out "
                           "or pass --force to overwrite it")
    path.mkdir(parents=True, exist_ok=True)
    return path


class atomic_write:
    """Context manager yielding a temporary path next to ``path``, renamed onto it on success
    (and removed on failure), so readers never see a half-written file."""

    def __init__(self, path):
        self.path = Path(path)

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                   dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def write_text(path, text: str) -> None:
    with atomic_write(path) as tmp:
        tmp.write_text(text)


def write_json(path, data) -> None:
    write_text(path, json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(obj):
    import numpy as np
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def write_parquet(path, frame) -> None:
    with atomic_write(path) as tmp:
        frame.to_parquet(tmp, index=False)


def save_figure(path, fig, dpi: int = 130) -> None:
    with atomic_write(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=Path(path).suffix.lstrip("."))
