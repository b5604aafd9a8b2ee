"""The one error type that commands turn into a one-line message and exit code 1."""

from __future__ import annotations

from pathlib import Path


class DataError(Exception):
    """Bad input data: the message names the file and what is wrong with it."""

    def __init__(self, path: str | Path | None, problem: str):
        self.path = None if path is None else str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)

    def __reduce__(self):
        # A worker process or a Dask worker sends a failing frame's error back: keep its path and problem.
        return (DataError, (self.path, self.problem))
