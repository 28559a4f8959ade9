"""Numbered progress events of one identification task (the convention of :mod:`normalform.progress`)."""

from __future__ import annotations

from typing import Any

from ..progress import Progress, progress_reporter, report_progress


class TaskReporter:
    """Send the steps of one task to a ``progress=`` value as :class:`~normalform.progress.ProgressEvent`.

    ``callback`` is the resolved reporter (None when silent); pass it on to the functions a task
    calls, so that ``progress=True`` draws all of them with one printer.  Each call is one step:
    ``done`` counts the calls (or is given), ``data`` holds ``stage`` and the step's numbers, and
    the message reads ``[task] stage: text``.
    """

    def __init__(self, progress: Progress, task: str, total: int | None = None) -> None:
        self.callback = progress_reporter(progress)
        self.task, self.total, self.done = task, total, 0

    def __call__(self, stage: str, text: str, *, done: int | None = None, **data: Any) -> None:
        self.done = self.done + 1 if done is None else max(self.done, int(done))
        if self.callback is not None:
            report_progress(self.callback, self.task, self.done, self.total, f"[{self.task}] {stage}: {text}",
                            stage=stage, **data)
