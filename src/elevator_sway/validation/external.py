"""The report's external parts (cross-checks, validation), each in its own process with a time limit.

A part that cannot run (its module or package missing, an error, a timeout) becomes an :class:`External`
with a ``reason`` instead of a ``value``, so that the report shows "not available: <reason>" and goes on.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

__all__ = ["External", "ExternalJob"]


@dataclass
class External:
    """The outcome of one external part: ``value`` when it ran, else ``reason`` (why it is not available)."""

    name: str
    value: object = None
    reason: str = ""
    wall_time: float = float("nan")
    used_kwargs: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.reason


def _external_child(conn, module: str, function: str, kwargs: dict, log_path: str = "") -> None:
    """Child process: call module.function(**kwargs restricted to what it accepts); send (status, payload, ...)."""
    import importlib
    import inspect
    import traceback

    try:
        os.setsid()  # its own process group: a timeout ends it and anything it started, nothing else
    except OSError:
        pass
    _die_with_parent()
    import signal
    import sys

    # a timeout sends SIGTERM: exit through Python so that the child's locks and temporary files are released
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if log_path:  # C-level output (OpenSees, FMUs) goes to the part's log, not into the report's terminal
        fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
    start = time.perf_counter()
    try:
        try:
            mod = importlib.import_module(module)
        except ImportError as e:
            conn.send(("missing", f"{module} is not importable ({type(e).__name__}: {e})", 0.0, []))
            return
        func = getattr(mod, function, None)
        if func is None:
            conn.send(("missing", f"{module} has no function {function}()", 0.0, []))
            return
        params = inspect.signature(func).parameters
        takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
        use = {k: v for k, v in kwargs.items() if takes_any or k in params}
        value = func(**use)
        conn.send(("ok", value, time.perf_counter() - start, sorted(use)))
    except BaseException as e:  # noqa: BLE001 - every failure becomes a reason on the page
        tb = traceback.format_exc(limit=6)
        conn.send(("error", f"{module}.{function} raised {type(e).__name__}: {e}\n{tb}",
                   time.perf_counter() - start, []))
    finally:
        conn.close()


def _die_with_parent() -> None:
    """Linux: end this process when the report's process ends (so an interrupted report leaves nothing running)."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class ExternalJob:
    """module.function(**kwargs) running in a spawned process, collected with a deadline."""

    def __init__(self, name: str, module: str, function: str, kwargs: dict, timeout: float, log_path: str = "") -> None:
        import multiprocessing

        self.name, self.timeout, self.log_path = name, timeout, log_path
        ctx = multiprocessing.get_context("spawn")
        self._conn, child_conn = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_external_child, args=(child_conn, module, function, kwargs, log_path),
                                 name=f"report-{name}")
        self._start = time.perf_counter()
        self._proc.start()
        child_conn.close()

    def result(self) -> External:
        remaining = self.timeout - (time.perf_counter() - self._start)
        ready = self._conn.poll(max(0.0, remaining))
        if not ready:
            self._stop()
            return External(self.name, reason=self._with_log(f"timed out after {self.timeout:g} s (stopped)"),
                            wall_time=time.perf_counter() - self._start)
        try:
            status, payload, wall, used = self._conn.recv()
        except EOFError:
            self._proc.join(5)
            return External(self.name, reason=self._with_log(f"the process ended without a result (exit code "
                                                             f"{self._proc.exitcode})"),
                            wall_time=time.perf_counter() - self._start)
        self._proc.join(10)
        if self._proc.is_alive():
            self._stop()
        if status == "ok":
            return External(self.name, value=payload, wall_time=wall, used_kwargs=used)
        return External(self.name, reason=self._with_log(payload), wall_time=wall)

    def _with_log(self, reason: str) -> str:
        first, sep, rest = reason.partition("\n")
        return f"{first} (output of the process: {self.log_path})" + sep + rest if self.log_path else reason

    def _stop(self) -> None:
        """End the child's process group (made by the child itself, setsid): politely first, then for sure."""
        import signal

        for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)):
            try:
                os.killpg(self._proc.pid, sig)
            except (OSError, ProcessLookupError):
                if sig == signal.SIGKILL:
                    self._proc.kill()
            self._proc.join(grace)
            if not self._proc.is_alive():
                return
