"""What every command shares: error handling, --json output, --force, progress on stderr."""

from __future__ import annotations

import functools
import json
import math
import signal
import sys
import threading
from pathlib import Path

import click

from ..errors import DataError

# The parameters that name a command's outputs: `out` (-o / OUT), `report`, `sheet`, and any `*_out`
# (`--truth-out`). Every other click.Path parameter is an input.
OUTPUT_PARAMS = ("out", "report", "sheet")


# Seeds as numpy takes them; a negative or huge --seed is a usage error, not a traceback.
SEED = click.IntRange(0, 2**32 - 1)
# The synthetic camera (distortion) every renderer uses unless told: `synth field`, `synth uniform` and
# `synth run` share it, so that tables fitted on one default set fit the others (the bundled samples
# were rendered by camera 7).
CAMERA_SEED = 7


def camera_seed_option(fn):
    """--camera-seed (alias --coefficients-seed): which synthetic camera's distortion a set is rendered
    with; the same value in two sets = the same camera. The callback receives `coefficients_seed`."""
    return click.option("--camera-seed", "--coefficients-seed", "coefficients_seed", type=SEED, default=CAMERA_SEED,
                        show_default=True,
                        help="Synthetic camera (its chromatic distortion); the same in every synth command by default.")(fn)


def _check_finite_options(kwargs: dict) -> None:
    """Every float option is finite (click's FloatRange lets NaN through, as NaN fails no comparison)."""
    ctx = click.get_current_context(silent=True)
    for p in ctx.command.params if ctx is not None else ():
        if isinstance(p.type, click.types.FloatParamType):
            v = kwargs.get(p.name)
            for x in v if isinstance(v, (tuple, list)) else (v,):
                if isinstance(x, float) and not math.isfinite(x):
                    raise click.BadParameter(f"{x!r} is not a finite number", ctx=ctx, param=p)


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every `finally` and atomic write cleans up."""


def _on_sigterm(signum, frame):
    raise Terminated()


def writes_tables(fn):
    """Mark a command that writes a tables bundle: its `-o` may name its `--tables` (cli.md's in-place
    update); put it just above @run_command."""
    fn.writes_tables = True
    return fn


def run_command(fn):
    """What every command's body runs inside: outputs checked against inputs before any work; a
    DataError as one line on stderr and exit 1 (no traceback); SIGINT (Ctrl-C) exits 130 and SIGTERM
    143, after the atomic writes in flight have removed their temporaries."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, _on_sigterm)
            # Also where the shell started us with SIGINT ignored (a background job): Ctrl-C or kill -INT
            # then still unwinds and cleans up.
            signal.signal(signal.SIGINT, signal.default_int_handler)
        _check_finite_options(kwargs)
        try:
            check_outputs_against_inputs(kwargs, getattr(wrapper, "writes_tables", False))
            return fn(*args, **kwargs)
        except DataError as e:
            click.echo(f"error: {e}", err=True)
            sys.exit(1)
        except KeyboardInterrupt:
            click.echo("error: interrupted (SIGINT); no output written", err=True)
            sys.exit(130)
        except Terminated:
            click.echo("error: terminated (SIGTERM); no output written", err=True)
            sys.exit(143)

    return wrapper


def _path_params(kwargs: dict) -> tuple[list[tuple[str, Path]], list[tuple[str, Path]]]:
    """(outputs, inputs) among the current command's click.Path parameters, as (option, path)."""
    ctx = click.get_current_context(silent=True)
    outs, ins = [], []
    if ctx is None:
        return outs, ins
    for p in ctx.command.params:
        if not isinstance(p.type, click.Path) or kwargs.get(p.name) in (None, "", ()):
            continue
        value = kwargs[p.name]
        values = value if isinstance(value, (tuple, list)) else (value,)
        opt = max(p.opts, key=len) if isinstance(p, click.Option) else p.human_readable_name
        is_out = p.name in OUTPUT_PARAMS or p.name.endswith("_out")
        (outs if is_out else ins).extend(("--tables" if "--tables" in p.opts else opt, Path(v)) for v in values)
    return outs, ins


def check_outputs_against_inputs(kwargs: dict, tables_in_place: bool = False) -> None:
    """Refuse an output that is, contains or lies inside one of the command's inputs, before any work
    (an output replaced with --force would destroy the input). The one exception is cli.md's in-place
    update of a bundle: `--tables T -o T` for a command that writes tables (@writes_tables)."""
    outs, ins = _path_params(kwargs)
    for _, out in outs:
        o = out.resolve()
        for opt, inp in ins:
            if not inp.exists():
                continue
            i = inp.resolve()
            if o == i:
                if tables_in_place and opt == "--tables":
                    continue
                raise DataError(out, f"is the input {opt} {inp}: choose another output (it would replace its input)")
            if o in i.parents:
                raise DataError(out, f"contains the input {opt} {inp}: choose an output outside the inputs")
            if i in o.parents:
                raise DataError(out, f"lies inside the input {opt} {inp}: choose an output outside the inputs")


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
    """A progress bar on stderr for work that takes more than a moment. Where stderr is not a terminal
    (piped, logged) click would print the label alone; there each tenth of the work is a line instead."""
    if sys.stderr.isatty():
        return click.progressbar(iterable, label=label, length=length, file=sys.stderr)
    return _LineProgress(iterable, label, length)


class _LineProgress:
    """click.progressbar's interface (a context manager, iterated, .update(n)) as plain lines on stderr."""

    def __init__(self, iterable, label: str, length: int | None):
        self.iterable, self.label = iterable, label
        if length is None and iterable is not None:
            try:
                length = len(iterable)
            except TypeError:
                length = None
        self.length, self.pos, self._shown = length, 0, -1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if exc[0] is None and self.length and self._shown < 10:
            click.echo(f"{self.label} {self.length}/{self.length}", err=True)
        return False

    def update(self, n: int = 1) -> None:
        self.pos += n
        if self.length:
            tenth = min(10, self.pos * 10 // self.length)
            if tenth > self._shown:
                self._shown = tenth
                click.echo(f"{self.label} {self.pos}/{self.length}", err=True)

    def __iter__(self):
        for item in self.iterable if self.iterable is not None else range(self.length or 0):
            yield item
            self.update(1)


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
