"""Ctrl-C and SIGTERM during a run: raised in the loop, deferred while results are written.

:func:`install` (the command line does it) turns SIGINT and SIGTERM into
:class:`KeyboardInterrupt` (:class:`Terminated` for SIGTERM), so the loop ends with what it
recorded. Once the loop is over, :func:`defer` makes a further signal only note itself: the
post-processing and the export then finish, and the result is marked incomplete
(:func:`received`). Without :func:`install` (latcosim used as a library) both are no-ops.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (a :class:`KeyboardInterrupt`, so it ends the loop the same way)."""


_state = {"installed": False, "deferred": False, "received": None, "previous": {}}


def _handler(number, frame) -> None:
    name = signal.Signals(number).name
    if _state["deferred"]:
        if _state["received"] is None and _state.get("writing"):
            print(f"latcosim: {name} received: finishing the write (results marked "
                  "incomplete)", file=sys.stderr)
        _state["received"] = name
        return
    _state["received"] = name
    raise Terminated() if number == signal.SIGTERM else KeyboardInterrupt()


def install(raising: bool = True) -> None:
    """Handle SIGINT and SIGTERM as described above (main thread only); with ``raising``
    false a signal is only noted until :func:`arm` (a KeyboardInterrupt inside an import
    of a C extension turns into an ImportError, or makes Python exit by SIGINT later)."""
    if _state["installed"] or threading.current_thread() is not threading.main_thread():
        return
    for number in (signal.SIGINT, signal.SIGTERM):
        _state["previous"][number] = signal.signal(number, _handler)
    _state.update(installed=True, deferred=not raising, received=None)


def arm() -> None:
    """From now on a signal raises; one noted before raises now."""
    if not _state["installed"]:
        return
    _state["deferred"] = False
    if _state["received"] == "SIGTERM":
        raise Terminated()
    if _state["received"]:
        raise KeyboardInterrupt()


def defer() -> None:
    """From now on a signal is noted, not raised."""
    if _state["installed"]:
        _state["deferred"] = True
        _state["writing"] = True


def received() -> str | None:
    """The name of the signal received since :func:`install` (None if none)."""
    return _state["received"]


def restore() -> None:
    """Back to the handlers from before :func:`install`."""
    if not _state["installed"]:
        return
    for number, previous in _state["previous"].items():
        signal.signal(number, previous)
    _state.update(installed=False, deferred=False, previous={}, writing=False)


PARENT_ENV = "LATCOSIM_PARENT_PID"
"""Environment variable naming the sweep process: a run started by a sweep dies with it
(:func:`die_with_parent`)."""


def die_with_parent() -> None:
    """In a run started by a sweep: get SIGTERM when the sweep dies (Linux parent-death
    signal; elsewhere a thread watching the parent), so no run outlives its sweep."""
    parent = os.environ.get(PARENT_ENV)
    if not parent or not parent.isdigit():
        return
    parent = int(parent)
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(1, int(signal.SIGTERM), 0, 0, 0) == 0  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent:  # the sweep died before the signal was armed
        os.kill(os.getpid(), signal.SIGTERM)
        return
    if not armed:
        def watch():
            while os.getppid() == parent:
                time.sleep(1.0)
            os.kill(os.getpid(), signal.SIGTERM)

        threading.Thread(target=watch, daemon=True, name="latcosim-parent-watch").start()
