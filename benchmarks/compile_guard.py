"""A guard for timed windows: no XLA compile (or retrace, or persistent-cache load) may fall inside one.

A throughput figure whose window holds a compile measures the compiler, and a ratio of two such figures
changes with the window's length. ``with no_compiles("ours, 10 iterations"):`` records JAX's own compile
events (``jax.monitoring``: tracing, lowering, backend compile, compilation-cache reads) while the block
runs and raises :class:`CompileInWindow` naming them when there was one. :class:`CompileLog` does the
same for windows that a library times itself (Brax's training epochs): mark each window's end and ask
which windows saw a compile.
"""

from __future__ import annotations

import contextlib
import time

import jax

WATCHED = ("/jax/core/compile/", "/jax/compilation_cache/")


class CompileInWindow(RuntimeError):
    """A compile happened inside a timed window; the figure would not be a steady-state one."""


class CompileLog:
    """Every watched JAX compile event (name, seconds, wall time) from construction to :meth:`close`."""

    def __init__(self):
        self.events: list[tuple[str, float, float]] = []
        jax.monitoring.register_event_duration_secs_listener(self._listen)

    def _listen(self, event: str, duration: float, **kwargs) -> None:
        if event.startswith(WATCHED):
            self.events.append((event, float(duration), time.perf_counter()))

    def between(self, start: float, stop: float) -> list[tuple[str, float, float]]:
        """The events recorded in the wall-time interval [start, stop) (``time.perf_counter``)."""
        return [e for e in self.events if start <= e[2] < stop]

    def close(self) -> None:
        jax.monitoring.unregister_event_duration_listener(self._listen)


def describe(events) -> str:
    return ", ".join(f"{name.rsplit('/', 1)[-1]} {seconds:.3f} s" for name, seconds, _ in events)


@contextlib.contextmanager
def no_compiles(label: str):
    """Raise :class:`CompileInWindow` after the block if JAX compiled (or traced) anything inside it."""
    log = CompileLog()
    start = time.perf_counter()
    try:
        yield log
    finally:
        log.close()
    inside = log.between(start, time.perf_counter())
    if inside:
        raise CompileInWindow(
            f"{label}: {len(inside)} compile event(s) inside the timed window ({describe(inside)})"
        )
