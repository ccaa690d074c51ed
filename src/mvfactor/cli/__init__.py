"""The ``mvfactor`` command line: a thin layer over the library, one module per command.

Every user error (a missing file, a bad header, an unknown option value, data
that cannot determine the motion) is one line on stderr and exit code 2, with
no traceback and no output files; a self-calibration the quality gate judges poor
is exit code 3, likewise (unless --accept-poor-calibration). Warnings are one line
each on stderr.

The commands: :mod:`~mvfactor.cli.reconstruct`, :mod:`~mvfactor.cli.calibrate`,
:mod:`~mvfactor.cli.evaluate`, :mod:`~mvfactor.cli.convert`, :mod:`~mvfactor.cli.simulate`,
:mod:`~mvfactor.cli.report`, :mod:`~mvfactor.cli.plot` and :mod:`~mvfactor.cli.demo`;
the option groups they share in :mod:`~mvfactor.cli.options`, the reading of the tracks
in :mod:`~mvfactor.cli.reading`. This module holds the group (``cli``) and the entry
point (``main``, the console script ``mvfactor``).
"""

from __future__ import annotations

import sys
import warnings
from typing import NoReturn, TextIO

import click

from mvfactor.cli import (
    calibrate,
    convert,
    demo,
    evaluate,
    plot,
    reconstruct,
    report,
    simulate,
)
from mvfactor.cli.options import verbosity_options
from mvfactor.errors import (
    MvfactorError,
    PoorCalibrationError,
    PoorSyncError,
    command_line_spelling,
)

__all__ = ["EXIT_POOR_CALIBRATION", "EXIT_USER_ERROR", "cli", "main"]

EXIT_USER_ERROR = 2
#: A self-calibration judged poor by the quality gate (nothing written).
EXIT_POOR_CALIBRATION = 3


def _versions() -> str:
    import numpy
    import scipy

    from mvfactor import __version__

    return f"mvfactor {__version__} (numpy {numpy.__version__}, scipy {scipy.__version__})"


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    click.echo(f"mvfactor: warning: {message}", err=True)


def _print_version(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        click.echo(_versions())
        ctx.exit(0)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--version",
    is_flag=True,
    expose_value=False,
    is_eager=True,
    callback=_print_version,
    help="Show the versions of mvfactor, numpy and scipy.",
)
def cli() -> None:
    """Recover the 3-D motion of a moving body from 2-D points in several uncalibrated views.

    Factorization after Tan, Kawabata & Ishikawa: the tracks of F synchronised
    cameras, P points and T frames form a 2F x PT measurement matrix of rank 3
    under affine cameras, which factors into cameras times 3-D points.
    """


for _command in (
    demo.demo,
    reconstruct.reconstruct,
    calibrate.calibrate,
    evaluate.evaluate,
    convert.convert,
    simulate.simulate,
    report.report,
    plot.plot,
):
    cli.add_command(_command)


# Every command, and the group itself (`mvfactor --quiet reconstruct ...`), takes
# -q/--quiet and -v/--verbose.
for _command in (cli, *cli.commands.values()):
    verbosity_options(_command)


def _fail(message: str, code: int = EXIT_USER_ERROR) -> NoReturn:
    click.echo(f"mvfactor: error: {message}", err=True)
    sys.exit(code)


def main(argv: list[str] | None = None) -> None:
    """Run the command line; user errors exit with code 2 and one line on stderr."""
    from mvfactor import progress

    warnings.showwarning = _show_warning
    previous = progress.mode()
    progress.configure("auto")  # a bar on a terminal, silence in pipes and logs
    try:
        with command_line_spelling():  # messages name options as --person N, not person=N
            code = cli.main(args=argv, prog_name="mvfactor", standalone_mode=False)
    except click.UsageError as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # `mvfactor` alone: the help
            click.echo(exc.format_message())
            sys.exit(0)
        context = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx is not None else ""
        _fail(f"{exc.format_message()}{context}")
    except click.ClickException as exc:
        _fail(exc.format_message())
    except click.exceptions.Abort:
        _fail("interrupted.")
    except (PoorCalibrationError, PoorSyncError) as exc:
        _fail(str(exc), EXIT_POOR_CALIBRATION)
    except MvfactorError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        _fail("interrupted.")
    finally:
        progress.configure(previous)
    sys.exit(code if isinstance(code, int) else 0)
