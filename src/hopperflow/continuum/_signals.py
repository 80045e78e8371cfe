"""SIGINT and SIGTERM during a continuum solve: honoured promptly, on every rank at once.

Python runs a signal handler only between bytecodes, and an exception raised inside a
PETSc callback (a residual assembly, a Newton monitor) comes back as a PETSc error that a
failed-attempt handler would swallow. Under ``mpiexec`` a rank that stops on its own
leaves the others waiting in a collective for ever. So while :class:`Interrupts` is
active a signal only records itself; :meth:`Interrupts.check` -- called at points every
rank passes in the same order (each Newton iteration, each stage, after the mesh) --
agrees on it over the communicator and raises what the previous handler would have
raised (``KeyboardInterrupt`` for SIGINT; the command line's ``Terminated`` for
SIGTERM), on all ranks together. On one rank the handler also raises at once, so that
pure-Python phases stop immediately; a swallowed copy is raised again at the next check.
"""

from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupts:
    """A context manager: signals are recorded while active and raised at :meth:`check`."""

    def __init__(self, comm):
        self.comm = comm
        self.pending = 0
        self.previous = {}

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self.previous[sig] = signal.signal(sig, self._record)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:  # a signal recorded after the last check is not dropped:
                self.check()  # every rank leaves the solve here together (collective)
        finally:
            for sig, handler in self.previous.items():
                signal.signal(sig, handler)
            self.previous = {}

    def _record(self, signum, frame) -> None:
        self.pending = self.pending or signum
        if self.comm.size == 1:
            self._raise(signum)

    def _raise(self, signum) -> None:
        handler = self.previous.get(signum)
        if callable(handler):
            handler(signum, None)  # raises (KeyboardInterrupt, the CLI's Terminated)
        raise KeyboardInterrupt

    def interrupted(self) -> int:
        """The signal recorded on any rank (0 for none); collective."""
        if self.comm.size == 1:
            return self.pending
        from mpi4py import MPI

        return int(self.comm.allreduce(self.pending, op=MPI.MAX))

    def check(self) -> None:
        """Raise on every rank if any rank has received a signal; collective."""
        signum = self.interrupted()
        if signum:
            self.pending = signum
            self._raise(signum)


class _Idle:
    """Stands in for :class:`Interrupts` outside a solve (checks nothing)."""

    pending = 0

    def check(self) -> None:
        return None

    def interrupted(self) -> int:
        return 0


IDLE = _Idle()
