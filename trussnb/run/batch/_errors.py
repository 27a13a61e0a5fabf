"""The batch's two exceptions: it cannot start (:class:`BatchError`), it was
interrupted (:class:`BatchInterrupted`)."""
from __future__ import annotations

from typing import Sequence

__all__ = ["BatchError", "BatchInterrupted"]


class BatchError(ValueError):
    """The batch cannot start (bad case, parameter or notebook); nothing has run."""


class BatchInterrupted(KeyboardInterrupt):
    """The batch was interrupted (Ctrl-C); what ran is stamped, the rest is not.

    Parameters
    ----------
    done : list of str
        Cases this batch ran to the end (passed or failed), stamped so.
    stopped : list of str
        Cases stopped while running, stamped "interrupted" (rerun next time).
    not_run : list of str
        Cases that never started: their stamps are as before.
    report : str, optional
        The report notebook, when it was the one interrupted.
    """

    def __init__(self, done: Sequence[str], stopped: Sequence[str], not_run: Sequence[str],
                 report: str | None = None):
        self.done, self.stopped, self.not_run = list(done), list(stopped), list(not_run)
        self.report = report
        super().__init__(self.line())

    def line(self) -> str:
        """The one line the command line prints.

        Returns
        -------
        str
            The cases done, those stopped, the report or the rest not run, and that
            a rerun resumes.
        """
        said = [f"{len(self.done)} case(s) done"]
        if self.stopped:
            said.append(f"{len(self.stopped)} stopped ({', '.join(self.stopped)})")
        if self.report:
            said.append(f"{self.report} not finished (the previous one kept)")
        elif self.not_run:
            said.append(f"the rest ({len(self.not_run)}) not run")
        return f"interrupted: {', '.join(said)}; run again to resume"
