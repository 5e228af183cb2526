"""The sweep's progress bar: points done / failed / remaining, with tqdm's rate and ETA."""

from __future__ import annotations

from typing import Any


class Progress:
    """A tqdm bar over the points still to compute (cached points are not counted in the rate)."""

    def __init__(self, total: int, name: str, enabled: bool = True) -> None:
        from tqdm import tqdm

        self.done = self.failed = self.infeasible = 0
        self._bar: Any = tqdm(total=total, desc=name, unit="pt", disable=not enabled, dynamic_ncols=True)
        self._show()

    def _show(self, ahead: int = 0) -> None:
        remaining = max(0, int(self._bar.total or 0) - int(self._bar.n) - ahead)
        self._bar.set_postfix(done=self.done, infeasible=self.infeasible, failed=self.failed,
                              remaining=remaining, refresh=False)

    def point(self, status: str) -> None:
        """One point finished with ``status``."""
        self.points([status])

    def points(self, statuses: list[str]) -> None:
        """A chunk's points finished with these statuses (one redraw for the chunk)."""
        self.done += len(statuses)
        self.failed += sum(s == "error" for s in statuses)
        self.infeasible += sum(s in ("infeasible", "invalid", "relaxed") for s in statuses)
        self._show(ahead=len(statuses))
        self._bar.update(len(statuses))

    def set_total(self, total: int) -> None:
        """Adjust the expected number of runs (boundary searches learn it as they go)."""
        self._bar.total = max(total, int(self._bar.n))
        self._show()
        self._bar.refresh()

    def close(self) -> None:
        self._bar.close()
