"""The signals that stop a command cleanly: SIGINT (Ctrl-C), SIGTERM and SIGHUP (a terminal
that closes) raise :class:`Interrupted` in the main thread while :func:`signals_interrupt`
is active, so that the command removes its partial output, stops its workers and says so
in one line (exit code 128 + the signal's number)."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading

#: The signals that stop a command cleanly (a terminal that closes sends SIGHUP).
INTERRUPTS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: A signal that landed where Python ignores exceptions is delivered again after this (s).
SIGNAL_REDELIVERY_S = 0.01


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP, raised in the main thread by :func:`signals_interrupt`."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum, self.name = int(signum), signal.Signals(signum).name


#: The signals received while the latest :func:`signals_interrupt` was active (the latest
#: last): kept when it ends, since a command reports its error after leaving it, and
#: cleared when the next one starts.
_received: list[int] = []


def interrupt_in(error: BaseException) -> KeyboardInterrupt | None:
    """The interrupt (an :class:`Interrupted`, or a KeyboardInterrupt) that ``error`` is or
    was raised from, else None: a signal that lands while an extension module initializes
    comes out as an ImportError whose cause is the interrupt. A signal that landed while an
    extension converted its arguments comes out as an error that does not say so (a
    TypeError of pybind11, the interrupt dropped): any error after a signal
    :func:`signals_interrupt` received is that signal's interrupt."""
    seen, first = set(), error
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    if first is not None and _received:
        return Interrupted(_received[-1])
    return None


@contextlib.contextmanager
def signals_interrupt():
    """SIGINT, SIGTERM and SIGHUP (:data:`INTERRUPTS`) raise Interrupted, once: they are
    then ignored while the command stops its workers and closes its files. A signal this
    process was started ignoring (e.g. SIGINT in a background job, SIGHUP under nohup)
    stays ignored. A signal that lands in a destructor or a weakref callback, where Python
    ignores (and prints) exceptions, is raised again as soon as that code returns: it is
    never lost."""
    previous = {}
    unraisable_hook = sys.unraisablehook

    def handler(signum, _frame):
        for number in previous:
            signal.signal(number, signal.SIG_IGN)
        _received.append(int(signum))
        raise Interrupted(signum)

    def unraisable(info):
        if isinstance(info.exc_value, Interrupted):  # ignored there: deliver it again,
            signum = info.exc_value.signum  # from another thread once this code is left
            signal.signal(signum, handler)
            again = threading.Timer(SIGNAL_REDELIVERY_S, signal.pthread_kill,
                                    (threading.main_thread().ident, signum))
            again.daemon = True
            again.start()
            return
        unraisable_hook(info)

    sys.unraisablehook = unraisable
    _received.clear()

    for number in INTERRUPTS:
        current = signal.getsignal(number)
        if current is not signal.SIG_IGN:
            previous[number] = current
            signal.signal(number, handler)
    try:
        yield
    finally:
        for number, current in previous.items():
            signal.signal(number, current)
        sys.unraisablehook = unraisable_hook
