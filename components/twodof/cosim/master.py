"""The co-simulation master: checks a loop, then steps its FMUs on integer ticks.

Timing contract
---------------
Time is integer ticks of the base step ``h``: ``t_k = t_0 + k·h``, never an accumulated
float. Each FMU has a period that is an integer multiple ``n·h`` and is stepped at the ticks
``k ≡ 0 (mod n)`` with step size ``n·h``. Outputs never feed through (FMI 2.0 forbids
reading outputs after setting inputs without a step in between), so:

* ``gauss-seidel`` (default): FMUs are stepped in role order — controllers, then plants,
  then others (sources are evaluated before all of them). A controller samples ``y(t_k)``
  and returns ``u_k``, which the plant then integrates over ``[t_k, t_{k+n})``: no
  computation delay, as the papers' discrete designs assume.
* ``jacobi``: every due FMU gets its inputs from the values of the previous exchange, then
  all step, then all outputs are read (what parallel masters such as libcosim do). This
  adds one period of delay on every FMU-to-FMU connection.

FMI 2.0 and 3.0 FMUs run in one loop, each with its own calls (``fmi2DoStep`` or
``fmi3DoStep`` …) and the same order and floating-point operations. An FMI 3.0 step that
sets ``terminateSimulation`` (or returns early, which twodof never allows) stops the run
cleanly: :attr:`Master.terminated` says where, and the rows up to that communication point
are the result.

Recording: row ``k`` of the result holds every signal as it stands at communication point
``t_k``: sources evaluated at ``t_k`` and FMU outputs as returned by the step that ended at
``t_k``. A sampled controller's output in row ``k`` is therefore the value it held over
``[t_{k−1}, t_k)``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from ctypes import POINTER, Array, _Pointer, addressof, byref, c_bool, c_double, c_uint, cast
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from twodof.cosim import interrupts
from twodof.cosim.checks import CheckedLoop, available_memory
from twodof.cosim.fmu import FMUDescription, FMUInstance
from twodof.cosim.loop_model import (
    LIMIT_CHECK_TICKS,
    ORDERS,
    ROLES,
    Component,
    Connection,
    Divergence,
    Loop,
)
from twodof.cosim.pool import InstancePool
from twodof.errors import ConfigError, FMUCallError, RunTimeoutError

_log = logging.getLogger("twodof")

# the loop's data model is re-exported here, where most callers import it from
__all__ = ["LIMIT_CHECK_TICKS", "ORDERS", "ROLES", "Component", "Connection", "Divergence",
           "Loop", "Master", "Termination", "available_memory", "simulate"]


@dataclass(frozen=True)
class Termination:
    """Where an FMI 3.0 FMU stopped the run from its ``fmi3DoStep``.

    Attributes
    ----------
    component : str
        The component whose step asked to stop.
    time : float
        The communication point the step started from [s]: the last row of the result.
    reason : str
        ``terminateSimulation`` (the FMU asked to end the simulation) or ``earlyReturn``
        (it returned before the end of the step, which twodof does not allow).
    """

    component: str
    time: float
    reason: str

    def __str__(self) -> str:
        what = ("asked to terminate the simulation (terminateSimulation)"
                if self.reason == "terminateSimulation" else
                "returned early (earlyReturn, not allowed by twodof)")
        return (f"FMU {self.component!r}: fmi3DoStep from t = {self.time:g} s {what}; the "
                f"run stopped there, with the rows up to t = {self.time:g} s")


class _TerminatedError(Exception):
    """Raised inside the loop when an FMI 3.0 step stops the run (see :class:`Termination`)."""

    def __init__(self, termination: Termination):
        super().__init__(str(termination))
        self.termination = termination


class _Slot:
    """Per-component run-time data of the hot loop (value references, buffers, calls)."""

    __slots__ = ("c", "deferred", "do_step", "early", "early_ref", "event_ref", "first",
                 "fmi3", "get_real", "in_buf", "in_vr", "instance", "last_ref", "links", "n_in",
                 "n_out", "name", "out_ptr", "out_vr", "pending", "period", "read_ptr",
                 "scaled", "set_real", "stride", "terminate", "terminate_ref")

    # set by Master._start (declared here for the type checker; __slots__ holds the storage)
    instance: FMUInstance
    c: int | None  # the fmi2Component (fmi3Instance) handle
    fmi3: bool  # FMI 3.0: the calls below are fmi3DoStep, fmi3SetFloat64, fmi3GetFloat64
    do_step: Any  # the library's raw fmi2DoStep, fmi2SetReal and fmi2GetReal (ctypes)
    set_real: Any
    get_real: Any
    n_in: int
    in_vr: Array[c_uint]
    in_buf: Array[c_double]
    n_out: int
    out_vr: Array[c_uint]
    out_ptr: _Pointer[c_double]
    read_ptr: _Pointer[c_double]
    first: int

    def __init__(self, name: str, stride: int, period: float):
        self.name = name
        self.stride = stride
        self.period = period
        self.links: list[tuple[int, int]] = []
        self.scaled: list[tuple[int, int, float, float]] = []
        self.deferred = False  # outputs published when the step ends, not when it starts
        self.pending: Any = None
        self.fmi3 = False
        # fmi3DoStep's out arguments, allocated once (byref: passed as they are each tick)
        self.terminate, self.early = c_bool(), c_bool()
        self.terminate_ref, self.early_ref = byref(self.terminate), byref(self.early)
        self.event_ref, self.last_ref = byref(c_bool()), byref(c_double())


class Master:
    """Check a :class:`Loop` and run it.

    All checks happen in the constructor, before any FMU is instantiated: a
    :class:`~twodof.cosim.checks.CheckedLoop` (:attr:`checks`) reads the FMU files, variable
    names, causalities, types, periods and parameter values, and the master runs what it
    checked. Errors are :class:`ConfigError` naming the key and value, or
    :class:`FMULoadError` for an unusable FMU file. What the checks found is offered here
    too (:attr:`loop`, :attr:`step`, :attr:`n_ticks`, :attr:`descriptions`, …).

    With a ``pool`` (:class:`~twodof.cosim.pool.InstancePool`) the FMUs stay extracted and
    their instances loaded after the run, and the next master on the same pool resets and
    reuses them (sweeps); without one each run loads and frees its own.

    ``engine`` (default: the loop's :attr:`Loop.engine`) chooses who steps the ticks
    (:data:`twodof.choices.ENGINES`): ``auto`` runs blocks of ticks in the compiled
    loop where it can be built and falls back to the Python loop otherwise; ``compiled``
    insists (a :class:`ConfigError` here if it is unavailable); ``python`` runs the
    reference loop. Both give the same results to the bit; :attr:`engine_used` says which
    one ran.
    """

    def __init__(self, loop: Loop, pool: InstancePool | None = None,
                 engine: str | None = None):
        self.checks = CheckedLoop(loop, pool, engine)
        self.engine_used: str | None = None
        self.partial_results: pd.DataFrame | None = None
        self.divergence: Divergence | None = None
        #: set when an FMI 3.0 FMU stopped the last run (terminateSimulation, earlyReturn)
        self.terminated: Termination | None = None

    # -- what the checks found ------------------------------------------------------------

    @property
    def loop(self) -> Loop:
        """The loop as given."""
        return self.checks.loop

    @property
    def pool(self) -> InstancePool | None:
        """The instance pool the run takes its FMUs from, if any."""
        return self.checks.pool

    @property
    def engine(self) -> str:
        """Who steps the ticks, as checked (:data:`twodof.choices.ENGINES`)."""
        return self.checks.engine

    @property
    def step(self) -> float:
        """The base step [s]."""
        return self.checks.step

    @property
    def n_ticks(self) -> int:
        """The number of base steps from start to stop time."""
        return self.checks.n_ticks

    @property
    def descriptions(self) -> dict[str, FMUDescription]:
        """Each component's model description, by component name."""
        return self.checks.descriptions

    @property
    def strides(self) -> dict[str, int]:
        """Each component's period in base steps, by component name."""
        return self.checks.strides

    @property
    def connections(self) -> list[Connection]:
        """The checked connections (ports resolved, conversions derived)."""
        return self.checks.connections

    @property
    def record_columns(self) -> list[str]:
        """The recorded signals, in the results' column order."""
        return self.checks.record_columns

    def parameter_values(self, name: str) -> dict[str, Any]:
        """Return the values component ``name`` runs with (:meth:`CheckedLoop.parameter_values`)."""
        return self.checks.parameter_values(name)

    def component_of(self, role: str, model_identifiers: tuple[str, ...], key: str,
                     value: object = None) -> str:
        """Return the first component of ``role`` whose FMU is one of ``model_identifiers``.

        Parameters
        ----------
        role : str
            ``"plant"``, ``"controller"`` … (:data:`twodof.cosim.loop_model.ROLES`).
        model_identifiers : tuple of str
            Accepted FMU model identifiers (``("QubeServo2",)``).
        key, value : str, object
            The scenario key (and its value) that asked, for the error.

        Raises
        ------
        ConfigError
            No such component, naming ``key`` and ``value``.
        """
        for comp in self.loop.components:
            if (comp.role == role
                    and self.descriptions[comp.name].model_identifier in model_identifiers):
                return comp.name
        raise ConfigError(f"needs a {role} FMU among {', '.join(model_identifiers)}",
                          key=key, value=value)

    def real_name(self, comp: str, var: str) -> str:
        """Return the FMU's own name of ``var`` (a port or a variable name) in ``comp``."""
        return self.checks.real_name(comp, var)

    def check_parameter(self, component: str, name: str, value: Any, key: str) -> None:
        """Check one parameter value as the loop's own are checked (ConfigError if not)."""
        self.checks.check_parameter(component, name, value, key)

    def record_bytes(self) -> int:
        """Return the memory a run allocates for its results [bytes]."""
        return self.checks.record_bytes()

    def check_record_fits(self) -> None:
        """Refuse a run whose records would not fit in the available memory."""
        self.checks.check_record_fits()

    # -- running -------------------------------------------------------------------------

    def _ordered(self) -> list[Component]:
        """Return the components in stepping order: the explicit order, else by role."""
        order = self.loop.order
        if not isinstance(order, str):
            position = {name: i for i, name in enumerate(order)}
            return sorted(self.loop.components, key=lambda c: position[c.name])
        return sorted(self.loop.components, key=lambda c: ROLES.index(c.role))

    def run(self, timeout: float | None = None,
            sink: Callable[[np.ndarray, np.ndarray], None] | None = None,
            sink_every: int = 16384, keep: bool = True) -> pd.DataFrame:
        """Run the loop from ``start_time`` to ``stop_time``.

        Parameters
        ----------
        timeout : float, optional
            Wall-clock limit [s]. Checked between communication points (every
            :data:`LIMIT_CHECK_TICKS` ticks and after any step that took long), so a single
            FMU call that never returns cannot be cut short in-process.
        sink : callable, optional
            ``sink(times, rows)`` receives the recorded rows as the run goes, in blocks of
            ``sink_every`` rows and then the rest (also the rows before a failure), so a
            caller can write results incrementally; shapes ``(m,)`` and ``(m, columns)``.
        sink_every : int
            Rows per block handed to ``sink``.
        keep : bool
            Keep every row in memory and return them (default). ``False`` streams: only one
            block of rows (``sink_every``, rounded up to a multiple of
            :data:`LIMIT_CHECK_TICKS`) is held at a time, sources are evaluated block by
            block, and memory stays bounded whatever the stop time; needs a ``sink``. The
            rows are the same to the bit either way.

        Returns
        -------
        pandas.DataFrame
            Column ``time`` [s] and one column per recorded signal, ``n_ticks + 1`` rows
            (fewer if the loop diverged: then the rows up to and including the first one
            outside :attr:`Loop.limits`, and :attr:`divergence` says where). With
            ``keep=False``, only the rows of the last block (all went to the sink).

        Raises
        ------
        FMUCallError
            If an FMU returns error or fatal; its ``results`` attribute holds the rows up to
            the last good communication point (with ``keep=False``: those of the last
            block; the sink got them all).
        RunTimeoutError
            If the run exceeds ``timeout``; ``results`` as for FMUCallError.
        KeyboardInterrupt
            Re-raised after the FMUs are freed; ``self.partial_results`` then holds the
            rows up to the last completed communication point.
        ConfigError
            With ``keep``, if the rows would not fit in the memory available (before any
            FMU is instantiated; :meth:`check_record_fits`).
        ValueError
            If ``keep`` is False without a ``sink``.
        """
        if not keep and sink is None:
            raise ValueError("a streaming run (keep=False) needs a sink for its rows")
        if keep:
            self.check_record_fits()
        loop = self.loop
        h, t0, n = self.step, float(loop.start_time), self.n_ticks
        names = self.record_columns
        self.divergence = None
        self.terminated = None
        self._deadline = None if timeout is None else time.monotonic() + float(timeout)
        self._timeout = timeout
        self._sink, self._sink_every, self._sunk = sink, max(1, int(sink_every)), 0
        column = {name: i for i, name in enumerate(names)}
        blocks = -(-self._sink_every // LIMIT_CHECK_TICKS) * LIMIT_CHECK_TICKS
        rec = _Record(list(loop.sources.values()), len(names), t0, h, n,
                      n + 1 if keep else blocks)
        self._rec = rec
        values = (c_double * len(names))()
        values_np = np.ctypeslib.as_array(values)
        slots: list[_Slot] = []
        with interrupts.deferred():
            return self._run(loop, rec, slots, values, values_np, column, names)

    def _run(self, loop: Loop, rec: _Record, slots: list[_Slot], values: Any,
             values_np: np.ndarray, column: dict[str, int], names: list[str]) -> pd.DataFrame:
        """Start the FMUs, step them, and stop cleanly on a failure or a Ctrl-C."""
        t0 = float(loop.start_time)
        k = 0
        try:
            for comp in self._ordered():
                slots.append(self._start(comp, t0, values, column))
            values_np[:rec.n_sources] = rec.sources[0]
            k = self._run_ticks(slots, values, values_np, rec, jacobi=loop.order == "jacobi")
        except _TerminatedError as stop:
            k = self._progress
            bad = (self._first_divergent(rec, rec.base, k + 1) if self.checks.limit_columns
                   else None)
            if bad is None:
                self.terminated = stop.termination
                _log.warning("%s", stop.termination)
            self._flush(rec, k + 1 if bad is None else bad + 1)
            return rec.frame(k + 1 if bad is None else bad + 1, names)
        except (FMUCallError, KeyboardInterrupt, RunTimeoutError) as exc:
            k = self._progress
            # a second Ctrl-C inside a pythonfmu FMU's code comes back as its fmi2Fatal: it
            # is the user's interrupt, not the FMU's failure
            interrupted = isinstance(exc, KeyboardInterrupt) or interrupts.requested()
            if isinstance(exc, FMUCallError) and not interrupted and self.checks.limit_columns:
                # a loop that left its bounds before an FMU failed (e.g. on an infinite
                # input) has diverged: report that, with the rows up to the crossing
                bad = self._first_divergent(rec, rec.base, k + 1)
                if bad is not None:
                    self._flush(rec, bad + 1)
                    return rec.frame(bad + 1, names)
            self._flush(rec, k + 1)
            frame = rec.frame(k + 1, names)
            if interrupted:
                self.partial_results = frame
                if isinstance(exc, KeyboardInterrupt):
                    raise
                raise KeyboardInterrupt from None
            if isinstance(exc, FMUCallError | RunTimeoutError):
                exc.results = frame
            raise
        finally:
            for slot in slots:
                if self.pool is not None:
                    self.pool.release(slot.instance)
                else:
                    slot.instance.close()
            if self.pool is None:
                self._cleanup()
        self._flush(rec, k + 1)
        return rec.frame(k + 1, names)

    def _flush(self, rec: _Record, stop: int) -> None:
        """Hand the rows ``[sunk, stop)`` to the sink (once each)."""
        if self._sink is not None and stop > self._sunk:
            lo, hi = self._sunk - rec.base, stop - rec.base
            with interrupts.critical():  # a Ctrl-C waits until the block is written
                self._sink(rec.times[lo:hi], rec.rows[lo:hi])
                self._sunk = stop

    def _advance(self, rec: _Record, k: int, ticks: Any = None) -> None:
        """At tick ``k``, the end of a full block: hand it to the sink, start the next."""
        self._flush(rec, k)
        rec.fill(k)
        if ticks is not None:
            ticks.rebase(k)

    def _cleanup(self) -> None:
        for desc in self.descriptions.values():
            desc.cleanup()

    def _start(self, comp: Component, t0: float, values: Any, column: dict[str, int]) -> _Slot:
        desc = self.descriptions[comp.name]
        stride = self.strides[comp.name]
        slot = _Slot(comp.name, stride, stride * self.step)
        start_values = {self.real_name(comp.name, n): v for n, v in comp.parameters.items()}
        if self.pool is not None:
            slot.instance, used = self.pool.acquire(desc, comp.name)
            try:
                if used:
                    slot.instance.reinitialize(t0, start_values)
                else:
                    slot.instance.initialize(t0, start_values)
            except FMUCallError:
                self.pool.release(slot.instance)  # failed: closed, not kept
                raise
        else:
            slot.instance = FMUInstance(desc, comp.name)
            slot.instance.initialize(t0, start_values)
        slot.c = slot.instance.component
        slot.fmi3 = slot.instance.fmi_version == 3
        slot.do_step = slot.instance.do_step
        slot.set_real = slot.instance.set_real
        slot.get_real = slot.instance.get_real
        conns = [c for c in self.connections if c.target.partition(".")[0] == comp.name]
        targets = [(c.source, self.real_name(comp.name, c.target.partition(".")[2]))
                   for c in conns]
        slot.n_in = len(targets)
        slot.in_vr = (c_uint * max(1, slot.n_in))(*[desc.variables[v].vr for _, v in targets])
        slot.in_buf = (c_double * max(1, slot.n_in))()
        # Outputs are read into one contiguous block of the shared value array.
        own = [name for name in column if name.partition(".")[0] == comp.name]
        first = column[own[0]] if own else 0
        if own and [column[o] for o in own] != list(range(first, first + len(own))):
            raise AssertionError("recorded columns of one component must be contiguous")
        slot.n_out = len(own)
        slot.out_vr = (c_uint * max(1, slot.n_out))(
            *[desc.variables[self.real_name(comp.name, o.partition(".")[2])].vr for o in own])
        slot.out_ptr = cast(addressof(values) + first * 8, POINTER(c_double))
        slot.first = first
        # A slow FMU's outputs after doStep(t_k, T) are its values at t_k + T: others see
        # them from t_k + T on. A sampled controller in Gauss-Seidel order is the exception
        # of the timing contract: it computes u_k at t_k and holds it over [t_k, t_k + T).
        slot.deferred = stride > 1 and (comp.role != "controller"
                                        or self.loop.order == "jacobi")
        if slot.deferred and slot.n_out:
            slot.pending = (c_double * slot.n_out)()
            slot.read_ptr = cast(slot.pending, POINTER(c_double))
        else:
            slot.read_ptr = slot.out_ptr
        for i, conn in enumerate(conns):
            if conn.scale is None and conn.offset == 0.0:
                slot.links.append((i, column[conn.source]))
            else:
                slot.scaled.append((i, column[conn.source], conn.factor, float(conn.offset)))
        if slot.n_out:
            status = (slot.get_real(slot.c, slot.out_vr, slot.n_out, slot.out_ptr, slot.n_out)
                      if slot.fmi3 else
                      slot.get_real(slot.c, slot.out_vr, slot.n_out, slot.out_ptr))
            if status > 1:
                raise slot.instance.fail(slot.instance.function("GetReal"), status, t0)
        return slot

    def _run_ticks(self, slots: list[_Slot], values: Any, values_np: np.ndarray,
                   rec: _Record, jacobi: bool) -> int:
        """Step all ticks, in the compiled loop if the engine allows, else in Python."""
        ticks = None
        if self.engine != "python":
            from twodof.cosim.kernel import CompiledTicks, KernelUnavailableError

            try:
                ticks = CompiledTicks(slots, values, rec.rows, rec.sources, rec.t0, rec.h,
                                      jacobi)
            except KernelUnavailableError as exc:
                _log.debug("compiled loop unavailable, stepping in Python: %s", exc)
        if ticks is None:
            self.engine_used = "python"
            return self._run_ticks_python(slots, values, values_np, rec, jacobi)
        self.engine_used = "compiled"
        return self._run_ticks_compiled(ticks, slots, values_np, rec)

    def _run_ticks_compiled(self, ticks: Any, slots: list[_Slot], values_np: np.ndarray,
                            rec: _Record) -> int:
        """Step all ticks in blocks of :data:`LIMIT_CHECK_TICKS` in the compiled loop.

        Between blocks it does what the Python loop does at those ticks (divergence check,
        deadline, sink, the next block of a streaming run), so results, divergence rows and
        failures are the same. With a timeout the kernel also checks the clock after every
        tick and stops the block when the time left is used up, as the Python loop does
        after a step that took long.
        """
        t0, h, n = rec.t0, rec.h, rec.n
        checked = 0
        limited = bool(self.checks.limit_columns)
        deadline = self._deadline
        sink_every = self._sink_every if self._sink is not None else 0
        k = 0
        while k < n:
            interrupts.check()
            if limited and k - checked >= LIMIT_CHECK_TICKS:
                bad = self._first_divergent(rec, checked, k)
                if bad is not None:
                    return bad
                checked = k
            if deadline is not None and time.monotonic() > deadline:
                assert self._timeout is not None  # a deadline comes from a timeout
                raise RunTimeoutError(float(self._timeout), t0 + (k - 1) * h if k else t0)
            if k == rec.end:
                self._advance(rec, k, ticks)
            elif sink_every and k - self._sunk >= sink_every:
                self._flush(rec, k)
            end = min(n, k + LIMIT_CHECK_TICKS)
            self._progress = k
            budget = None if deadline is None else deadline - time.monotonic()
            try:
                failure = ticks.run(k, end, budget)
            except BaseException:  # Ctrl-C, raised as the call returns: the block is done
                self._progress = max(ticks.tick, 0)
                raise
            if isinstance(failure, str):  # "budget": as the Python loop after a long step
                assert self._timeout is not None
                self._progress = ticks.tick
                raise RunTimeoutError(float(self._timeout), t0 + ticks.tick * h)
            if failure is not None:
                self._progress = ticks.tick
                index, function, status = failure
                slot = slots[index]
                t = t0 + ticks.tick * h
                if function in ("terminateSimulation", "earlyReturn"):
                    raise _TerminatedError(Termination(slot.name, t, function))
                raise slot.instance.fail(slot.instance.function(function), status,
                                         t + slot.period if function == "GetReal" else t)
            k = end
        if n == rec.end:
            self._advance(rec, n, ticks)
        return self._last_row(slots, values_np, rec, checked)

    def _last_row(self, slots: list[_Slot], values_np: np.ndarray, rec: _Record,
                  checked: int) -> int:
        """Record row ``n`` (no step follows it) and check the rows not yet checked."""
        n = rec.n
        self._progress = n
        values_np[:rec.n_sources] = rec.sources[n - rec.base]
        for s in slots:
            if s.deferred and s.n_out and n and not n % s.stride:
                values_np[s.first:s.first + s.n_out] = s.pending
        rec.rows[n - rec.base] = values_np
        if self.checks.limit_columns:
            bad = self._first_divergent(rec, checked, n + 1)
            if bad is not None:
                return bad
        return n

    def _run_ticks_python(self, slots: list[_Slot], values: Any, values_np: np.ndarray,
                          rec: _Record, jacobi: bool) -> int:
        """Step all ticks (the reference loop): sources, the record row, then the due FMUs."""
        t0, h, n = rec.t0, rec.h, rec.n
        n_src = rec.n_sources
        single_rate = all(s.stride == 1 for s in slots)
        deferred = [s for s in slots if s.deferred and s.n_out]
        checked = 0  # rows before this one passed the divergence check
        limited = bool(self.checks.limit_columns)  # once, not per tick
        deadline = self._deadline
        sink_every = self._sink_every if self._sink is not None else 0
        last_check = time.monotonic()
        for k in range(n):
            if not k % LIMIT_CHECK_TICKS:
                interrupts.check()
            if limited and k - checked >= LIMIT_CHECK_TICKS:
                bad = self._first_divergent(rec, checked, k)
                if bad is not None:
                    return bad
                checked = k
            if deadline is not None and (not k % LIMIT_CHECK_TICKS
                                         or time.monotonic() - last_check > 0.05):
                last_check = time.monotonic()
                if last_check > deadline:
                    assert self._timeout is not None  # a deadline comes from a timeout
                    raise RunTimeoutError(float(self._timeout), t0 + (k - 1) * h if k else t0)
            if k == rec.end:
                self._advance(rec, k)
            elif sink_every and k - self._sunk >= sink_every:
                self._flush(rec, k)
            self._progress = k
            t = t0 + k * h
            row = k - rec.base
            values_np[:n_src] = rec.sources[row]
            for s in deferred:  # steps that end at t_k make their outputs visible now
                if k and not k % s.stride:
                    values_np[s.first:s.first + s.n_out] = s.pending
            rec.rows[row] = values_np
            due = slots if single_rate else [s for s in slots if not k % s.stride]
            if jacobi:  # all inputs from the previous exchange, then all steps, then reads
                for s in due:
                    _push_inputs(s, values, t)
                for s in due:
                    _do_step(s, t)
                for s in due:
                    _pull_outputs(s, t)
            else:  # in role order, each FMU sees the outputs its predecessors just produced
                for s in due:
                    _push_inputs(s, values, t)
                    _do_step(s, t)
                    _pull_outputs(s, t)
        if n == rec.end:
            self._advance(rec, n)
        return self._last_row(slots, values_np, rec, checked)

    def _first_divergent(self, rec: _Record, start: int, stop: int) -> int | None:
        """Tick of the first bound violation in rows ``[start, stop)`` (sets divergence)."""
        first: tuple[int, int, float] | None = None
        lo, hi = start - rec.base, stop - rec.base
        for col, bound in self.checks.limit_columns:
            block = rec.rows[lo:hi, col]
            bad = np.flatnonzero(~(np.abs(block) <= bound))  # NaN counts as a violation
            if bad.size and (first is None or start + bad[0] < first[0]):
                first = (start + int(bad[0]), col, bound)
        if first is None:
            return None
        row, col, bound = first
        self.divergence = Divergence(self.record_columns[col], bound, rec.t0 + row * rec.h,
                                     float(rec.rows[row - rec.base, col]))
        return row

    _progress = 0


class _Record:
    """The rows of a run in memory: all of them, or one block at a time (streaming).

    Holds ``times``, ``sources`` and ``rows`` for the ticks ``[base, end)``; row ``i`` is
    tick ``base + i``. The arrays are allocated once and refilled in place for each block,
    so the compiled loop's pointers into them stay valid. Times are ``t0 + h k`` and the
    sources are evaluated on them block by block: the same values as over the whole run,
    since every source is a function of the time alone.
    """

    def __init__(self, sources: list[Any], n_columns: int, t0: float, h: float, n: int,
                 capacity: int):
        self._sources = sources
        self.n_sources = len(sources)
        self.t0, self.h, self.n = t0, h, n
        rows = min(capacity, n + 1)
        self.times = np.empty(rows)
        self.sources = np.empty((rows, self.n_sources))
        self.rows = np.empty((rows, n_columns))
        self.base = self.end = 0
        self.fill(0)

    def fill(self, base: int) -> None:
        """Start the block at tick ``base``: times, sources, and rows unset (NaN)."""
        m = min(len(self.times), self.n + 1 - base)
        self.base, self.end = base, base + m
        self.times[:m] = self.t0 + self.h * np.arange(base, base + m)
        for j, source in enumerate(self._sources):
            self.sources[:m, j] = np.asarray(source(self.times[:m]), dtype=float)
        self.rows.fill(np.nan)

    def frame(self, stop: int, names: list[str]) -> pd.DataFrame:
        """Return the rows of ticks ``[base, stop)`` as a DataFrame with a ``time`` column."""
        m = stop - self.base
        frame = pd.DataFrame(self.rows[:m], columns=names)
        frame.insert(0, "time", self.times[:m])
        return frame


def _push_inputs(s: _Slot, values: Any, t: float) -> None:
    """Copy the slot's connected values into its input buffer and set them."""
    if s.n_in:
        buf = s.in_buf
        for dst, src in s.links:
            buf[dst] = values[src]
        for dst, src, scale, offset in s.scaled:
            buf[dst] = scale * values[src] + offset
        if s.fmi3:
            status = s.set_real(s.c, s.in_vr, s.n_in, buf, s.n_in)
        else:
            status = s.set_real(s.c, s.in_vr, s.n_in, buf)
        if status > 1:
            raise s.instance.fail(s.instance.function("SetReal"), status, t)


def _do_step(s: _Slot, t: float) -> None:
    if not s.fmi3:
        status = s.do_step(s.c, t, s.period, 1)
        if status > 1:
            raise s.instance.fail("fmi2DoStep", status, t)
        return
    status = s.do_step(s.c, t, s.period, True, s.event_ref, s.terminate_ref, s.early_ref,
                       s.last_ref)
    if status <= 2 and (s.terminate.value or s.early.value):
        raise _TerminatedError(Termination(s.name, t, "terminateSimulation" if s.terminate.value
                                      else "earlyReturn"))
    if status > 1:
        raise s.instance.fail("fmi3DoStep", status, t)


def _pull_outputs(s: _Slot, t: float) -> None:
    """Read the slot's outputs straight into its block of the shared value array."""
    if s.n_out:
        if s.fmi3:
            status = s.get_real(s.c, s.out_vr, s.n_out, s.read_ptr, s.n_out)
        else:
            status = s.get_real(s.c, s.out_vr, s.n_out, s.read_ptr)
        if status > 1:
            raise s.instance.fail(s.instance.function("GetReal"), status, t + s.period)


def simulate(loop: Loop) -> pd.DataFrame:
    """Check and run ``loop``; shorthand for ``Master(loop).run()``."""
    return Master(loop).run()
