"""Worker processes that compute one function of the walk's points beside the walk itself
(``continuation``: each point's certified gait while the parent corrects the next points).

The workers are forked, so they inherit what the parent has built (the gait system, the
loaded compiled libraries) and receive only each call's small arguments; CasADi holds the GIL
while it evaluates, so threads would not run beside each other. A worker runs at the lowest
priority (it takes a core the others leave idle, and next to nothing from its parent on a
shared one), ignores SIGINT (a Ctrl-C stops the parent, which then ends its workers), leaves
when its parent is gone, and a worker that dies makes the parent raise ``WorkerLost`` instead
of waiting for it."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
from multiprocessing.connection import wait

#: how often (s) an idle worker checks that its parent still runs
PARENT_CHECK_S = 1.0

#: the socket buffers of a worker's pipe (bytes; the kernel caps them at its ``wmem_max`` /
#: ``rmem_max``): a point's certified gait pickles to ~240 kB, more than the default ~210 kB,
#: and a worker could not start its next call until the parent had read the last one
PIPE_BUFFER = 1 << 20
#: the workers' niceness above their parent's: on a core the parent needs they take almost
#: nothing from it, a core left idle they use whole
NICE = 19

_OPEN: list = []  # the parent's ends of the pipes of its live workers (a new worker closes them)


class WorkerLost(ChildProcessError):
    """A worker process died before returning the result of a call."""


def usable_cores() -> int:
    """The CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _serve(conn, own, fn, parent: int) -> None:
    """A worker's loop: (ticket, args) in, (ticket, "ok", fn(*args)) or (ticket, "error",
    exception) out, until the pipe closes or the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(NICE)
    for other in (own, *_OPEN):  # else the parent's death would not close this pipe
        other.close()
    while True:
        while not conn.poll(PARENT_CHECK_S):
            if os.getppid() != parent:
                return
        try:
            ticket, args = conn.recv()
        except (EOFError, OSError):  # the parent's end closed
            return
        try:
            out = (ticket, "ok", fn(*args))
        except Exception as exc:  # noqa: BLE001 - handed to the parent, raised there
            out = (ticket, "error", _sendable(exc))
        try:
            conn.send(out)
        except OSError:  # the parent is gone
            return
        except Exception as exc:  # noqa: BLE001 - the value cannot be pickled
            conn.send((ticket, "error", _sendable(exc)))


def _widen(conn) -> None:
    """Give the socket under a pipe's end ``PIPE_BUFFER`` bytes of buffer each way (where it
    is a socket: Linux's ``Pipe()`` is a socket pair)."""
    try:
        sock = socket.socket(fileno=os.dup(conn.fileno()))
    except OSError:
        return
    with sock:
        for option in (socket.SO_SNDBUF, socket.SO_RCVBUF):
            sock.setsockopt(socket.SOL_SOCKET, option, PIPE_BUFFER)


def _lost(process) -> WorkerLost:
    """The ``WorkerLost`` of the dead worker ``process``, with its exit code."""
    process.join()
    return WorkerLost(f"a worker process died (exit code {process.exitcode}) before returning")


def _sendable(exc: Exception) -> Exception:
    """``exc``, or a RuntimeError with its text when it cannot be pickled."""
    from multiprocessing.reduction import ForkingPickler

    try:
        ForkingPickler.dumps(exc)
    except Exception:  # noqa: BLE001 - any pickling failure
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


class Workers:
    """``jobs`` forked processes computing ``fn(*args)`` for the calls ``submit``ted (each to
    the least busy worker); ``result(ticket)`` returns (or raises) a call's outcome. A context
    manager: leaving it ends every worker, whatever ended the block."""

    def __init__(self, fn, jobs: int):
        context = mp.get_context("fork")
        self._workers, self._done, self._tickets, self._dropped = [], {}, 0, set()
        try:
            for _ in range(jobs):
                own, theirs = context.Pipe()
                for end in (own, theirs):
                    _widen(end)
                process = context.Process(
                    target=_serve, args=(theirs, own, fn, os.getpid()), daemon=True
                )
                process.start()
                theirs.close()
                _OPEN.append(own)
                self._workers.append((own, process, set()))
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def count(self) -> int:
        """How many workers there are."""
        return len(self._workers)

    def least_busy(self) -> int:
        """The calls under way at the least busy worker, once the results that have arrived
        are taken (without waiting; a worker that died is found here: ``WorkerLost``)."""
        if any(pending for _, _, pending in self._workers):
            self._receive(timeout=0)
        dead = next((process for _, process, _ in self._workers if not process.is_alive()), None)
        if dead is not None:  # with nothing under way its pipe would not show it
            raise _lost(dead)
        return min(len(pending) for _, _, pending in self._workers)

    def submit(self, *args) -> int:
        """Hand ``fn(*args)`` to the worker with the fewest calls under way; its ticket."""
        conn, process, pending = min(self._workers, key=lambda w: len(w[2]))
        self._tickets += 1
        try:
            conn.send((self._tickets, args))
        except OSError:  # its end of the pipe closed: it died
            raise _lost(process) from None
        pending.add(self._tickets)
        return self._tickets

    def result(self, ticket: int):
        """The outcome of the call ``ticket``: its value, or the exception it raised; a
        ``WorkerLost`` when its worker died."""
        while ticket not in self._done:
            self._receive()
        kind, value = self._done.pop(ticket)
        if kind == "error":
            raise value
        return value

    def abandon(self, ticket: int) -> None:
        """Drop the outcome of the call ``ticket`` when it comes (no longer wanted)."""
        if self._done.pop(ticket, None) is None:
            self._dropped.add(ticket)

    def ready(self, ticket: int) -> bool:
        """Has the outcome of the call ``ticket`` arrived (taken without waiting)?"""
        if ticket not in self._done and any(pending for _, _, pending in self._workers):
            self._receive(timeout=0)
        return ticket in self._done

    def _receive(self, timeout: float | None = None) -> None:
        """Wait for the busy workers (at most ``timeout`` s) and take every result that has
        arrived."""
        busy = [w for w in self._workers if w[2]]
        if not busy:
            raise RuntimeError("no call under way")
        ready = wait([w[0] for w in busy] + [w[1].sentinel for w in busy], timeout)
        for conn, process, pending in busy:
            took = False
            while (conn in ready or process.sentinel in ready) and conn.poll():
                try:
                    ticket, kind, value = conn.recv()
                except (EOFError, OSError):  # its end closed or reset: it died
                    break
                took = True
                pending.discard(ticket)
                if ticket in self._dropped:
                    self._dropped.discard(ticket)
                else:
                    self._done[ticket] = (kind, value)
            if not took and (process.sentinel in ready or conn in ready):
                raise _lost(process)

    def close(self) -> None:
        """End every worker (terminated: their calls' results are no longer wanted)."""
        for _, process, _ in self._workers:
            process.terminate()
        for conn, process, _ in self._workers:
            process.join(5)
            if process.is_alive():
                process.kill()
                process.join()
            if conn in _OPEN:
                _OPEN.remove(conn)
            conn.close()
        self._workers = []
