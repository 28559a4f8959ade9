"""One progress-reporting convention for every long computation.

Every public function that reports progress takes ``progress=``:

- ``False`` or ``None``: silent;
- ``True``: print -- a tqdm bar per task on stderr when tqdm is installed, otherwise one line
  per event on stderr;
- a callable: called with one :class:`ProgressEvent` per step (point, stage, pass).

The event's ``message`` is the line the printer shows; ``data`` holds the step's numbers
(the continuation's ``value``, ``label``, ``amplitude``, ...) for callbacks that act on them.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping, Union

from .errors import OptionTypeError

__all__ = ["ProgressEvent", "Progress", "report_progress", "progress_reporter", "print_event"]


def _empty() -> Mapping[str, Any]:
    return MappingProxyType({})


@dataclass(frozen=True)
class ProgressEvent:
    """One step of a long computation.

    Parameters
    ----------
    task : str
        What runs (``"continue_from_hopf"``, ``"simplest_normal_form"``, ...).
    done : int
        Steps finished so far (points computed, stages started, degrees done).
    total : int or None
        Steps expected, when known.
    message : str
        A one-line description of the step (what ``progress=True`` prints).
    data : mapping, optional
        The step's numbers (read-only).
    """

    task: str
    done: int
    total: int | None
    message: str
    data: Mapping[str, Any] = field(default_factory=_empty)

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))


#: What ``progress=`` accepts.
Progress = Union[bool, None, Callable[[ProgressEvent], Any]]


def print_event(event: ProgressEvent) -> None:
    """Print ``event.message`` as one line on stderr (the command line's progress output)."""
    print(event.message, file=sys.stderr, flush=True)


class _Printer:
    """``progress=True``: a tqdm bar per task when tqdm is installed, else one line per event."""

    def __init__(self) -> None:
        try:
            import tqdm  # optional dependency
        except ImportError:
            tqdm = None
        self._tqdm = tqdm
        self._bars: dict[str, Any] = {}

    def __call__(self, event: ProgressEvent) -> None:
        if self._tqdm is None:
            print_event(event)
            return
        bar = self._bars.get(event.task)
        if bar is None:
            bar = self._bars[event.task] = self._tqdm.tqdm(total=event.total, desc=event.task, file=sys.stderr,
                                                           dynamic_ncols=True, leave=True)
        if event.total is not None and bar.total != event.total:
            bar.total = event.total
        bar.n = event.done
        bar.set_postfix_str(event.message.strip()[:80], refresh=False)
        bar.refresh()
        if event.total is not None and event.done >= event.total:
            bar.close()
            del self._bars[event.task]


def progress_reporter(progress: Progress) -> Callable[[ProgressEvent], Any] | None:
    """The callable behind a ``progress=`` argument (None when silent).

    Raises
    ------
    OptionTypeError
        ``progress`` is neither a bool, None nor a callable.
    """
    if isinstance(progress, _Printer) or callable(progress):
        return progress
    if progress is True:
        return _Printer()
    if progress is None or progress is False:
        return None
    raise OptionTypeError(f"progress must be True, False/None or a callable receiving a ProgressEvent, "
                          f"got {type(progress).__name__}.")


def report_progress(progress, task: str, done: int, total: int | None = None, message: str = "", /,
                    **data: Any) -> None:
    """Send one :class:`ProgressEvent` to ``progress`` (a value of :func:`progress_reporter`, or None)."""
    if progress is not None:
        progress(ProgressEvent(task, int(done), total, message, data))
