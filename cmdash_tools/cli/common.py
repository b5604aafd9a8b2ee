"""What every command shares: error handling, --json output, --force, progress on stderr."""

from __future__ import annotations

import functools
import json
import sys

import click

from ..errors import DataError


def run_command(fn):
    """Turn DataError into one line on stderr and exit code 1 (no traceback)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except DataError as e:
            click.echo(f"error: {e}", err=True)
            sys.exit(1)

    return wrapper


def json_option(fn):
    return click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout instead of a summary.")(fn)


def force_option(fn):
    return click.option("--force", is_flag=True, help="Overwrite an existing output.")(fn)


def emit(summary: dict, as_json: bool, human: str | list[str]) -> None:
    """Print the command's result: the JSON object, or the human lines."""
    if as_json:
        click.echo(json.dumps(summary, default=_default))
    else:
        click.echo(human if isinstance(human, str) else "\n".join(human))


def _default(o):
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


def log(msg: str) -> None:
    """Progress and logs go to stderr, never stdout."""
    click.echo(msg, err=True)


def progress(iterable, label: str, length: int | None = None):
    """A progress bar on stderr for work that takes more than a moment."""
    return click.progressbar(iterable, label=label, length=length, file=sys.stderr)



def workers_option(fn):
    """`--workers N` and `--dask ADDRESS` for a command that works frame by frame (cmdash_tools.parallel).

    The command receives `workers` (an int, or None: every core) and `dask` (an address, or None); hand both
    to the library function, which hands them to cmdash_tools.parallel.map_frames.
    """
    def check(ctx, param, value):
        if value is not None and ctx.params.get("workers") is not None:
            raise click.UsageError("give --workers or --dask, not both")
        return value

    fn = click.option("--dask", "dask", metavar="ADDRESS", default=None, callback=check,
                      help="Spread the frames over a running Dask scheduler's workers (tcp://host:8786); needs "
                           "pip install 'cmdash-tools[dask]' and workers that can read the data (docs/parallel.md).")(fn)
    fn = click.option("--workers", "workers", type=click.IntRange(min=1), default=None, is_eager=True,
                      help="Worker processes on this machine (default: every core); the outputs do not depend on it.")(fn)
    return fn
