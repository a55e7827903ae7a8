"""The live view of a trial batch: a rich progress bar with running means, one line per trial."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    SpinnerColumn,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from bt_gasket.trials.batch import BatchReport, describe
from bt_gasket.trials.records import ResumePlan, TrialRecord


class ProgressDisplay:
    """Listens to run_batch and keeps the bar, the running means and the log lines."""

    def __init__(self, enabled: bool = True, console: Console | None = None) -> None:
        self.enabled = enabled
        self.console = console or Console(stderr=True)
        self.progress = Progress(
            SpinnerColumn(),
            TextColumn("[bold]trials"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[means]}"),
            TimeElapsedColumn(),
            TextColumn("left"),
            TimeRemainingColumn(),
            console=self.console,
            disable=not (enabled and self.console.is_terminal),
            transient=False,
        )
        self.task_id: TaskID | None = None
        self.records: list[TrialRecord] = []
        self.running = 0

    def __enter__(self) -> ProgressDisplay:
        self.progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.__exit__(None, None, None)

    def listener(self, event: str, payload: Any) -> None:
        if event == "plan":
            self._on_plan(payload)
        elif event == "start":
            self.running += 1
        elif event == "record":
            self.running -= 1
            self.records.append(payload)
            self._log(describe(payload))
            self._advance()
        elif event == "rerun":
            self.running -= 1
            task, reason = payload
            self._log(f"[yellow]{task.key}: lost ({reason}); it runs again")
        elif event == "lost":
            self.running -= 1
            task, reason = payload
            self._log(f"[yellow]{task.key}: lost again ({reason}); it reruns on resume")
            self._advance()

    def _on_plan(self, plan: ResumePlan) -> None:
        total = len(plan.todo)
        if plan.done:
            self._log(f"{len(plan.done)} trial(s) already finished in these results: skipped")
        if plan.superseded:
            self._log(f"{plan.superseded} earlier record(s) have other settings (tree file or "
                      "limits changed): those trials run again and the new records win")
        self.task_id = self.progress.add_task("trials", total=total, means=self._means())

    def _advance(self) -> None:
        if self.task_id is not None:
            self.progress.update(self.task_id, advance=1, means=self._means())

    def _means(self) -> str:
        scored = [r for r in self.records if r.insertion is not None]
        if not scored:
            return "mean align -  ins -"
        align = sum(r.alignment or 0.0 for r in scored) / len(scored)
        ins = sum(r.insertion or 0.0 for r in scored) / len(scored)
        wall = sum(r.wall_time for r in self.records) / len(self.records)
        done = sum((r.insertion or 0.0) >= 0.75 for r in scored)
        return (f"mean align {align:.0%} ins {ins:.0%}, {done}/{len(scored)} inserted 75%+, "
                f"{wall:.0f} s/trial")

    def _log(self, text: str) -> None:
        if self.enabled:
            self.progress.console.print(text, highlight=False)

    def print_report(self, report: BatchReport, out: Path) -> None:
        if not self.enabled:
            return
        ok = sum(1 for r in report.finished if r.status == "SUCCESS")
        self.console.print(
            f"{len(report.finished)} trial(s) finished in {report.wall_time:.0f} s "
            f"({ok} SUCCESS, {len(report.crashed)} CRASH), {report.skipped} skipped, "
            f"{report.reruns} rerun after a lost worker, {len(report.lost)} lost; "
            f"results in {out / 'trials.jsonl'}; "
            f"table: bt-gasket table {out}",
            highlight=False,
        )
