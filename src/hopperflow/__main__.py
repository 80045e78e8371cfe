import signal
import sys


class _Terminated(BaseException):
    """SIGTERM before hopperflow.cli.main installed its own handler."""


def _on_sigterm(signum, frame):
    raise _Terminated


if __name__ == "__main__":  # python -m hopperflow; importing the module runs nothing
    signal.signal(signal.SIGTERM, _on_sigterm)  # the subcommands' imports take a while
    try:
        from .cli import main

        code = main()
    except KeyboardInterrupt:
        sys.stderr.write("hopperflow: interrupted\n")
        code = 130
    except _Terminated:
        sys.stderr.write("hopperflow: terminated\n")
        code = 143
    sys.exit(code)
