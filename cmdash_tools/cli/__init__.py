"""The `cmdash` command line: click groups, one module per workflow (thin: parse, call, report)."""

from .groups import main  # noqa: F401

# Each workflow module attaches its commands to the groups when imported.
from . import (  # noqa: F401,E402
    bench, chroma, colortable, coretools, demo, odometry, overhead_cmds, synth_scene, tables_cmds, vision, world,
    logview,
)
from . import localization  # noqa: F401,E402
