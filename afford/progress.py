"""The one progress bar of the stages (simulate, learn-conditions, train-policy, replay,
experiment): ``label | bar | done/total | info | time``, on the stage's console.

A bar is transient (gone when the stage ends, which then prints its own result) except the
experiment's, which stays as the record of the sweep. ``enabled=False`` (tests, jobs of an
experiment, ``progress=False``) draws nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rich.console import Console, RenderableType
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class _WithAbove(Progress):
    """A progress display with a renderable above the bar, made afresh at every refresh (rich's
    documented way: override ``get_renderables``)."""

    def __init__(self, *columns: ProgressColumn, above: Callable[[], RenderableType],
                 **kwargs: object) -> None:
        self._above = above  # before rich's __init__, which may render already
        super().__init__(*columns, **kwargs)  # type: ignore[arg-type]

    def get_renderables(self) -> Iterable[RenderableType]:
        yield self._above()
        yield from super().get_renderables()


def progress_bar(label: str, console: Console | None, enabled: bool = True, *,
                 field: str | None = None, remaining: bool = False, percent: bool = False,
                 transient: bool = True,
                 above: Callable[[], RenderableType] | None = None) -> Progress:
    """A progress bar: ``label`` (may use ``{task.description}``), the bar, ``done/total`` (or
    the percentage with ``percent``), the task field ``field`` if given (set by
    ``Progress.update(task, field=...)``), then the time remaining (``remaining``) or elapsed.
    ``above``: made at every refresh and shown above the bar (the experiment's table of
    finished jobs)."""
    columns: list[ProgressColumn] = [TextColumn(label), BarColumn(),
                                     TaskProgressColumn() if percent else MofNCompleteColumn()]
    if field is not None:
        columns.append(TextColumn(f"{{task.fields[{field}]}}"))
    columns.append(TimeRemainingColumn() if remaining else TimeElapsedColumn())
    if above is not None:
        return _WithAbove(*columns, above=above, console=console, disable=not enabled,
                          transient=transient)
    return Progress(*columns, console=console, disable=not enabled, transient=transient)


__all__ = ["progress_bar"]
