"""`cmdash tables inspect` (import and export live with the colour tables)."""

from __future__ import annotations

import click

from ..io.tables import inspect_path
from .common import emit, json_option, run_command
from .groups import tables


@tables.command("inspect")
@click.argument("path", type=click.Path())
@json_option
@run_command
def inspect_cmd(path, as_json):
    """Read a table's header and provenance, or a whole bundle's manifest (each table checked)."""
    info = inspect_path(path)
    if "tables" in info:
        lines = [f"bundle {path}: {len(info['tables'])} table(s), all headers and checksums valid"]
        for name, t in info["tables"].items():
            lines.append(f"  {name:16s} {t['kind']:11s} dims {t['dims']} {t['dtype']:6s} {t['bytes']:8d} B  "
                         f"crc {t['crc32']}")
        for name, f in info.get("files", {}).items():
            lines.append(f"  {name:16s} file {f}")
    else:
        lines = [f"{path}: {info['kind']} table v{info['version']}, dims {info['dims']}, {info['dtype']}, "
                 f"{info['bytes']} B, crc {info['crc32']} (valid)"]
        if info.get("provenance"):
            lines.append(f"  provenance: {info['provenance']}")
        if info.get("manifest_error"):
            lines.append(f"  no provenance: {info['manifest_error']}")
    emit(info, as_json, lines)
