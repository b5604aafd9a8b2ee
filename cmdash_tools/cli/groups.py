"""The command groups, defined once; workflow modules attach their commands to them."""

import click

from .. import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="cmdash")
def main():
    """cmdash: calibration and vision toolkit for ERS-7 soccer robots.

    The groups follow the data workflow: synth (or record) data, calibrate, train, fit, build tables,
    evaluate, deploy. Every command prints a short summary, or one JSON object with --json.
    """


@main.group()
def synth():
    """Render labelled synthetic data with known truth."""


@main.group()
def calibrate():
    """Calibrate the robot's camera colours or the overhead camera."""


@main.group()
def train():
    """Train deployable tables from labelled data."""


@main.group()
def fit():
    """Fit model parameters from recorded runs."""


@main.group(name="eval")
def eval_():
    """Score the onboard core against ground truth."""


@main.group()
def tables():
    """Inspect, import and export deployable tables."""


@main.group()
def overhead():
    """Overhead-camera ground truth: field alignment, tracking, overlays."""


@main.group()
def core():
    """Build and test the onboard C++ core."""
