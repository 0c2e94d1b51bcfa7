"""What the ``dep-arm`` command promises whatever happens: one-line errors, documented exit codes,
strict JSON, prompt exits on signals.

Exit codes (also in docs/cli.md "Failure behaviour" and ``dep-arm --help``):

====  =======================================================================================
0     found (or the command did what it was asked)
1     searched and found nothing; the best candidate is still reported
2     bad input: a one-line message says which option, which value and what is valid
70    an unexpected error inside dep_arm (a bug): one line; ``--debug`` shows the traceback
74    the environment failed while writing an output (full disk, write error): the result is
      still printed, and no partial file is left
130   interrupted by SIGINT (Ctrl-C); 143: terminated by SIGTERM. Partial files are removed.
====  =======================================================================================
"""

from __future__ import annotations

import os
import signal
import sys
import traceback
import warnings

import typer
from typer.core import TyperGroup

try:  # typer >= 0.2x carries its own copy of click; earlier releases use click itself
    from typer._click import exceptions as _click
except ImportError:  # pragma: no cover - depends on the installed typer
    from click import exceptions as _click

from dep_arm._files import describe_os_error
from dep_arm.errors import DepArmError, OutputError
from dep_arm.strict_json import strict_json  # noqa: F401  (the CLI's JSON)

EXIT_FOUND = 0
EXIT_NOT_FOUND = 1
EXIT_USAGE = 2
EXIT_SOFTWARE = 70
EXIT_OUTPUT = 74
EXIT_SIGINT = 130
EXIT_SIGTERM = 143
#: The first signal's exit code and last line.
_SIGNAL_EXITS = {signal.SIGINT: (EXIT_SIGINT, "interrupted"), signal.SIGTERM: (EXIT_SIGTERM, "terminated")}


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like KeyboardInterrupt so that cleanups run."""


def _on_sigterm(signum, frame):
    from dep_arm._interrupt import note_signal

    note_signal(signum)
    raise Terminated()


def _on_sigint(signum, frame):
    from dep_arm._interrupt import note_signal

    note_signal(signum)
    raise KeyboardInterrupt


def fail(message: str, code: int = EXIT_USAGE) -> typer.Exit:
    """Print ``error: message`` on stderr; return the Exit to raise."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


def exit_code_for(error: DepArmError) -> int:
    return EXIT_OUTPUT if isinstance(error, OutputError) else EXIT_USAGE


def _silence_stdout() -> None:
    """After stdout failed (e.g. /dev/full), point it at /dev/null so the exit flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _from_echo(error: BaseException) -> bool:
    """Whether ``error`` was raised while echoing the command's output."""
    tb = error.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_name == "echo":
            return True
        tb = tb.tb_next
    return False


def _flush_stdout() -> None:
    try:
        sys.stdout.flush()
    except (OSError, ValueError) as error:
        _silence_stdout()
        raise OutputError(f"cannot write to standard output: {describe_os_error(error)}") from None


def _say(line: str) -> None:
    """One line on stderr, written straight to its file descriptor: the process may end with os._exit right
    after (which flushes nothing), and a library may have replaced or closed ``sys.stderr`` meanwhile."""
    try:
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError):
        pass
    for attempt in range(2):
        try:
            os.write(2, (line + "\n").encode())
            return
        except (KeyboardInterrupt, Terminated):  # a second signal during the write: write it again
            continue
        except OSError:
            return


class GuardedGroup(TyperGroup):
    """The root command group: runs a command and turns whatever happens into an exit code."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        # The command line itself (args from sys.argv), not an in-process call such as a test's CliRunner:
        # after a signal it ends with os._exit.
        whole_process = args is None and standalone_mode
        args = list(sys.argv[1:] if args is None else args)
        debug = "--debug" in args
        args = [a for a in args if a != "--debug"]
        if not debug:  # rerun's Rust log lines (e.g. its file writer on a full disk) are not the interface
            os.environ.setdefault("RUST_LOG", "off")
        else:  # the library's own switch: Ray's log lines reach the terminal (dep_arm.sweep.cluster)
            os.environ["DEP_ARM_DEBUG"] = "1"
        from dep_arm import _interrupt

        if whole_process:
            _interrupt.end_at_once_on_signal()
        code = self._run(args, prog_name, complete_var, debug, extra, whole_process)
        if not standalone_mode:
            return code
        signum = _interrupt.first_signal() if whole_process else None
        if signum in _SIGNAL_EXITS:  # the first signal decides the code, whatever its teardown raised after it
            if code != _SIGNAL_EXITS[signum][0]:
                _say(_SIGNAL_EXITS[signum][1])
            code = _SIGNAL_EXITS[signum][0]
        if code in (EXIT_SIGINT, EXIT_SIGTERM) and (whole_process or _interrupt.workers_running()):
            # No orderly interpreter shutdown around a computing kernel or a sweep's Ray (0.3-0.4 s under
            # load): every line and file is written by now; what the library left running is killed.
            if whole_process:  # a second Ctrl-C now would only print a traceback: the exit is decided
                for number in (signal.SIGINT, signal.SIGTERM):
                    signal.signal(number, signal.SIG_IGN)
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError, AttributeError):
                    pass
            _interrupt.end_process(code)
        sys.exit(code)

    def _run(self, args, prog_name, complete_var, debug, extra, whole_process=False) -> int:
        previous = previous_int = None
        try:
            previous = signal.signal(signal.SIGTERM, _on_sigterm)
            # KeyboardInterrupt as Python's own handler raises it, the signal noted first; a SIGINT the
            # parent ignores (a background job, nohup) stays ignored, as Python leaves it.
            if whole_process and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                previous_int = signal.signal(signal.SIGINT, _on_sigint)
        except ValueError:  # not the main thread (e.g. a test runner's worker): no handler
            pass
        try:
            with warnings.catch_warnings():
                if not debug:  # library warnings are not the interface; --debug shows them
                    warnings.simplefilter("ignore")
                rv = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                                  standalone_mode=False, **extra)
            if rv == EXIT_SIGINT:  # typer turns KeyboardInterrupt into Exit(130), returned here without a word
                _say("interrupted")
                return EXIT_SIGINT
            _flush_stdout()
            return rv if isinstance(rv, int) else EXIT_FOUND
        except typer.Exit as e:
            try:
                _flush_stdout()
            except OutputError as error:
                typer.echo(f"error: {error}", err=True)
                return EXIT_OUTPUT
            return e.exit_code
        except (typer.Abort, KeyboardInterrupt):  # typer.Abort: click's form of KeyboardInterrupt
            _say("interrupted")
            return EXIT_SIGINT
        except Terminated:
            _say("terminated")
            return EXIT_SIGTERM
        except _click.ClickException as e:
            if not e.format_message():  # no_args_is_help: the help was the answer
                return EXIT_USAGE
            hint = ""
            if isinstance(e, _click.UsageError) and e.ctx is not None:
                hint = f" (see {e.ctx.command_path} --help)"
            typer.echo(f"error: {e.format_message()}{hint}", err=True)
            return EXIT_USAGE
        except DepArmError as e:
            typer.echo(f"error: {e}", err=True)
            return exit_code_for(e)
        except OSError as e:
            where = "cannot write to standard output: " if _from_echo(e) else ""
            if where:
                _silence_stdout()
            if debug:
                traceback.print_exc()
            typer.echo(f"error: {where}{describe_os_error(e)}"
                       + ("" if debug or where else " (re-run with --debug for the traceback)"), err=True)
            return EXIT_OUTPUT
        except Exception as e:  # a bug: one line, the traceback on request
            if debug:
                traceback.print_exc()
            typer.echo(f"error: unexpected {type(e).__name__}: {e}"
                       + ("" if debug else " (re-run with --debug for the traceback)"), err=True)
            return EXIT_SOFTWARE
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
            if previous_int is not None:
                signal.signal(signal.SIGINT, previous_int)
