"""Randomised trial batches with the paper's protocol: run anywhere, resumable, never lost.

tasks (what one trial is), runner (run one in a worker), pools (local processes, Ray), batch
(the driver), records (the JSONL store), progress (the live view), table (Table 1 beside the
paper), preload (the fork server's warm imports). Import from those modules: the names this
package itself still offers are the old `bt_gasket.trials` module's, kept for one release.
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

_MOVED = {
    **dict.fromkeys(("TrialTask", "trial_key", "tree_name", "tree_files", "fingerprint",
                     "make_tasks", "code_version", "snapshot_trees", "PAPER_TIME_LIMIT"),
                    "tasks"),
    **dict.fromkeys(("run_trial", "CAMERAS"), "runner"),
    **dict.fromkeys(("run_batch", "BatchReport", "Listener", "describe", "WORKER_PRELOAD"),
                    "batch"),
    **dict.fromkeys(("ResumePlan", "plan_resume", "ResultsFile", "TrialRecord", "VisionScore",
                     "bin_label", "exclusive", "json_safe", "write_atomic"), "records"),
    **dict.fromkeys(("Crashed", "Executor", "Lost"), "pools"),
}


def __getattr__(name: str) -> Any:
    module = _MOVED.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(f"bt_gasket.trials.{name} moved to bt_gasket.trials.{module}.{name}; "
                  "the old name goes in the next release", DeprecationWarning, stacklevel=2)
    return getattr(importlib.import_module(f"bt_gasket.trials.{module}"), name)
