"""Run a loop in a child process, so that a timeout also stops an FMU call that never returns.

In-process, ``--timeout`` is checked between communication points: an FMU stuck inside
``fmi2DoStep`` cannot be stopped, and its code shares the master's interpreter (a pythonfmu
FMU's crash or ``sys.exit`` is the master's). :func:`run_isolated` runs the checked loop
in a fresh interpreter (``spawn``) that sends its rows back block by block over a pipe;
the parent writes them as they come (the same sink as an in-process run), watches the wall
clock, and on a timeout or Ctrl-C kills the child: the rows up to the last complete block
are kept. The child dies with the parent (``PR_SET_PDEATHSIG`` on Linux) and ignores
SIGINT (the parent decides). The results are the same to the bit as in-process: the same
master runs the same FMUs, only elsewhere.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable
from multiprocessing import get_context
from multiprocessing.connection import Connection as Pipe
from typing import Any

import numpy as np
import pandas as pd

from twodof.cosim import interrupts
from twodof.errors import FMUCallError, RunTimeoutError, TwodofError

__all__ = ["die_with_parent", "run_isolated"]

#: rows per block sent from the child (also the granularity of what a kill keeps)
BLOCK_ROWS = 1024


def die_with_parent(parent: int) -> None:
    """Make this process end when ``parent`` does, even one killed with ``kill -9``.

    On Linux the kernel sends SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``);
    the parent's pid is checked once after, since it may have died before the call.
    Elsewhere a child notices the broken pipe on its next message.
    """
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:
        os._exit(1)


def _child(pipe: Pipe, loop: Any, parent: int, block: int, engine: str) -> None:
    """Run the loop in the child (with the parent's engine); send its rows and how it ended."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    die_with_parent(parent)
    from twodof.cosim.master import Master

    try:
        master = Master(loop, engine=engine)
        master.run(sink=lambda t, rows: pipe.send(("rows", t, rows)), sink_every=block,
                   keep=False)
        pipe.send(("done", master.divergence))
    except FMUCallError as exc:
        pipe.send(("fmu", exc.component, exc.function, exc.status, exc.time, exc.log))
    except BaseException as exc:  # anything else, reported in the parent in one line
        pipe.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        pipe.close()


def run_isolated(master: Any, timeout: float | None = None,
                 sink: Callable[[np.ndarray, np.ndarray], None] | None = None,
                 keep: bool = True) -> pd.DataFrame:
    """Run ``master``'s loop in a child process; like :meth:`Master.run`.

    Parameters
    ----------
    master : Master
        The checked loop (nothing of it is instantiated here).
    timeout : float, optional
        Wall-clock limit [s], enforced by killing the child.
    sink : callable, optional
        ``sink(times, rows)`` for each block, as for :meth:`Master.run`.
    keep : bool
        Keep the rows and return them (otherwise only the sink gets them).

    Returns
    -------
    pandas.DataFrame
        ``time`` and the recorded columns; ``master.divergence`` is set as in-process.

    Raises
    ------
    FMUCallError, RunTimeoutError
        As in-process, with ``results`` set to the rows received.
    KeyboardInterrupt
        After a Ctrl-C (the child is killed); ``master.partial_results`` holds the rows.
    TwodofError
        The child failed otherwise or died (one line with its exit code).
    """
    context = get_context("spawn")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(send, master.loop, os.getpid(), BLOCK_ROWS,
                                  master.engine),
                            daemon=True)
    deadline = None if timeout is None else time.monotonic() + float(timeout)
    times: list[np.ndarray] = []
    rows: list[np.ndarray] = []

    def frame() -> pd.DataFrame:
        t = np.concatenate(times) if times else np.empty(0)
        data = np.concatenate(rows) if rows else np.empty((0, len(master.record_columns)))
        result = pd.DataFrame(data, columns=master.record_columns)
        result.insert(0, "time", t)
        return result

    master.divergence = None
    with interrupts.deferred():
        child.start()
        send.close()
        try:
            while True:
                interrupts.check()
                wait = 0.1 if deadline is None else min(0.1, deadline - time.monotonic())
                if deadline is not None and wait <= 0:
                    last = float(times[-1][-1]) if times else float(master.loop.start_time)
                    error = RunTimeoutError(float(timeout or 0), last)
                    error.results = frame()
                    raise error
                if not receive.poll(wait):
                    if not child.is_alive() and not receive.poll():
                        raise TwodofError(f"the isolated run ended without a result (exit "
                                          f"code {child.exitcode})")
                    continue
                try:
                    message = receive.recv()
                except EOFError:
                    child.join(1.0)
                    raise TwodofError(f"the isolated run ended without a result (exit code "
                                      f"{child.exitcode})") from None
                kind = message[0]
                if kind == "rows":
                    with interrupts.critical():
                        if sink is not None:
                            sink(message[1], message[2])
                        if keep:
                            times.append(message[1])
                            rows.append(message[2])
                elif kind == "done":
                    master.divergence = message[1]
                    return frame()
                elif kind == "fmu":
                    failure = FMUCallError(*message[1:])
                    failure.results = frame()
                    raise failure
                else:
                    raise TwodofError(f"the isolated run failed: {message[1]}")
        except KeyboardInterrupt:
            master.partial_results = frame()
            raise
        finally:
            if child.is_alive():
                child.kill()
            child.join(5.0)
            receive.close()
