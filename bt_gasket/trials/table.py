"""Table 1 of the paper, rebuilt from trial records and set beside the paper's own numbers.

Rows are (channel, tree); a tree's method is read from its file name (`binary_plus_recovery`
is Binary+ with recovery), so each twin row sits above the paper's row for that method.
Counts are per quartile bin of alignment and insertion, as the paper's human judge rated them;
"success" is insertion in the 75-100% bin.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from bt_gasket.trials.records import BIN_LABELS, TrialRecord, bin_index

CHANNEL_ORDER = ("straight", "curved", "trapezoid")
METHOD_ORDER = ("Diffusion Policy", "Unidirectional", "Binary Search", "Binary+")
METHOD_OF_TREE = {
    "unidirectional": "Unidirectional",
    "binary": "Binary Search",
    "binary_search": "Binary Search",
    "binary_plus": "Binary+",
    "diffusion_policy": "Diffusion Policy",
}


@dataclass(frozen=True)
class PaperRow:
    trials: str
    alignment: tuple[int, int, int, int]
    insertion: tuple[int, int, int, int]
    time_s: float  # the paper's stated typical completion time


# Table 1 of "Automating Deformable Gasket Assembly" (100 physical trials), and the times of its
# section "Completion Time Analysis" (procedural: ~3 min 30 s straight and curved, ~7 min
# trapezoid; the diffusion policy: 5 min 34 s mean).
PAPER_TABLE1: dict[tuple[str, str], PaperRow] = {
    ("straight", "Diffusion Policy"): PaperRow("1-10", (2, 0, 0, 8), (2, 0, 1, 7), 334.0),
    ("straight", "Unidirectional"): PaperRow("11-20", (6, 0, 1, 3), (6, 1, 1, 2), 210.0),
    ("straight", "Binary Search"): PaperRow("21-30", (0, 0, 0, 10), (0, 0, 0, 10), 210.0),
    ("straight", "Binary+"): PaperRow("31-40", (0, 0, 0, 10), (0, 0, 0, 10), 210.0),
    ("curved", "Unidirectional"): PaperRow("41-50", (5, 1, 0, 4), (7, 0, 1, 2), 210.0),
    ("curved", "Binary Search"): PaperRow("51-60", (0, 0, 4, 6), (1, 3, 6, 0), 210.0),
    ("curved", "Binary+"): PaperRow("61-70", (0, 0, 1, 9), (0, 0, 1, 9), 210.0),
    ("trapezoid", "Unidirectional"): PaperRow("71-80", (10, 0, 0, 0), (10, 0, 0, 0), 420.0),
    ("trapezoid", "Binary Search"): PaperRow("81-90", (9, 1, 0, 0), (9, 1, 0, 0), 420.0),
    ("trapezoid", "Binary+"): PaperRow("91-100", (9, 0, 1, 0), (9, 1, 0, 0), 420.0),
}


def method_of(tree: str) -> tuple[str | None, str]:
    """(paper method, variant) of a tree name: binary_plus_open_loop -> (Binary+, open loop)."""
    name = tree.lower().replace("-", "_")
    for prefix in sorted(METHOD_OF_TREE, key=len, reverse=True):
        if name == prefix or name.startswith(prefix + "_"):
            variant = name[len(prefix):].strip("_").replace("_", " ")
            return METHOD_OF_TREE[prefix], variant
    return None, name


@dataclass
class Row:
    """The twin's counts for one (channel, tree)."""

    channel: str
    tree: str
    method: str | None
    variant: str
    n: int = 0
    unscored: int = 0
    crashed: int = 0
    alignment: list[int] = field(default_factory=lambda: [0, 0, 0, 0])
    insertion: list[int] = field(default_factory=lambda: [0, 0, 0, 0])
    alignment_values: list[float] = field(default_factory=list)
    insertion_values: list[float] = field(default_factory=list)
    backend_times: list[float] = field(default_factory=list)
    wall_times: list[float] = field(default_factory=list)
    retries: int = 0
    recoveries: int = 0
    reasons: Counter[str] = field(default_factory=Counter)
    code_versions: set[str] = field(default_factory=set)

    @property
    def paper(self) -> PaperRow | None:
        return PAPER_TABLE1.get((self.channel, self.method)) if self.method else None

    @property
    def successes(self) -> int:
        return self.insertion[3]

    @property
    def mean_alignment(self) -> float:
        return _mean(self.alignment_values)

    @property
    def mean_insertion(self) -> float:
        return _mean(self.insertion_values)

    @property
    def mean_time(self) -> float:
        return _mean(self.backend_times)

    @property
    def mean_wall(self) -> float:
        return _mean(self.wall_times)


def scores_of(record: TrialRecord, scores: str) -> tuple[float | None, float | None]:
    """(alignment, insertion) by ground truth ("twin"), by camera ("vision"), or "auto"."""
    truth = (record.alignment, record.insertion)
    vision = (record.vision.alignment, record.vision.insertion) if record.vision else (None, None)
    if scores == "twin":
        return truth
    if scores == "vision":
        return vision
    return truth if truth[1] is not None else vision


def build_rows(records: Iterable[TrialRecord], scores: str = "auto") -> list[Row]:
    rows: dict[tuple[str, str], Row] = {}
    for rec in records:
        row = rows.get((rec.channel, rec.tree))
        if row is None:
            method, variant = method_of(rec.tree)
            row = rows[(rec.channel, rec.tree)] = Row(rec.channel, rec.tree, method, variant)
        row.n += 1
        row.code_versions.add(rec.code_version or "unrecorded")
        row.crashed += rec.status == "CRASH"
        row.retries += rec.retries
        row.recoveries += rec.recoveries
        row.wall_times.append(rec.wall_time)
        if rec.status != "SUCCESS":
            row.reasons[reason_kind(rec)] += 1
        if rec.backend_time > 0:
            row.backend_times.append(rec.backend_time)
        align, ins = scores_of(rec, scores)
        if align is None or ins is None or not (math.isfinite(align) and math.isfinite(ins)):
            row.unscored += 1
            continue
        row.alignment[bin_index(align)] += 1
        row.insertion[bin_index(ins)] += 1
        row.alignment_values.append(align)
        row.insertion_values.append(ins)
    return sorted(rows.values(), key=_row_order)


def reason_kind(record: TrialRecord) -> str:
    """A failure reason with its numbers blanked, so like failures count together."""
    text = record.reason or record.status
    prefix = ""
    if "last:" in text:  # "replan: gave up after 6 re-plans; last: check_seated: ..."
        prefix, text = "gave up re-planning, last ", text.split("last:", 1)[1]
    parts = [p.strip() for p in text.split(";")[0].split(":")]
    kind = prefix + ": ".join(parts[:3])
    return re.sub(r"[-+]?\d+(\.\d+)?", "#", kind)[:90]


def reasons_text(rows: Sequence[Row], top: int = 3) -> str:
    """The commonest ways each row's trials ended without SUCCESS."""
    out = []
    for row in rows:
        if row.reasons:
            common = "; ".join(f"{n}x {kind}" for kind, n in row.reasons.most_common(top))
            out.append(f"- {row.channel} / {row.tree}: {common}")
    return "\n".join(out)


def _row_order(row: Row) -> tuple[int, int, str, str]:
    channel = CHANNEL_ORDER.index(row.channel) if row.channel in CHANNEL_ORDER else 99
    method = METHOD_ORDER.index(row.method) if row.method in METHOD_ORDER else 99
    return channel, method, row.variant, row.tree


def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else float("nan")


def minutes(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "-"
    m, s = divmod(round(seconds), 60)
    return f"{m}:{s:02d}"


def pct(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{value:.0%}"


@dataclass
class Agreement:
    """How the camera-only scores agree with the twin's ground truth."""

    n: int
    alignment_mad: float
    insertion_mad: float
    alignment_bins_agree: float
    insertion_bins_agree: float


def vision_agreement(records: Iterable[TrialRecord]) -> Agreement | None:
    pairs: list[tuple[float, float, float, float]] = []
    for r in records:
        v = r.vision
        if (v is not None and r.alignment is not None and r.insertion is not None
                and v.alignment is not None and v.insertion is not None):
            pairs.append((r.alignment, r.insertion, v.alignment, v.insertion))
    if not pairs:
        return None
    n = len(pairs)
    return Agreement(
        n=n,
        alignment_mad=sum(abs(a - va) for a, _, va, _ in pairs) / n,
        insertion_mad=sum(abs(i - vi) for _, i, _, vi in pairs) / n,
        alignment_bins_agree=sum(bin_index(a) == bin_index(va) for a, _, va, _ in pairs) / n,
        insertion_bins_agree=sum(bin_index(i) == bin_index(vi) for _, i, _, vi in pairs) / n,
    )


# --- rendering ----------------------------------------------------------------------------

HEADER = ("Channel", "Method", "n",
          *(f"A {b}" for b in BIN_LABELS), *(f"I {b}" for b in BIN_LABELS),
          "mean A", "mean I", "time", "note")


def table_lines(rows: Sequence[Row]) -> list[tuple[str, ...]]:
    """Twin rows (named by tree), each group followed by the paper's row for its method."""
    lines: list[tuple[str, ...]] = []
    for i, row in enumerate(rows):
        notes = []
        if row.unscored:
            notes.append(f"{row.unscored} unscored")
        if row.crashed:
            notes.append(f"{row.crashed} crashed")
        if row.recoveries:
            notes.append(f"{row.recoveries} recoveries")
        if len(row.code_versions) > 1:
            notes.append(f"{len(row.code_versions)} code versions")
        lines.append((row.channel, row.tree, str(row.n),
                      *map(str, row.alignment), *map(str, row.insertion),
                      pct(row.mean_alignment), pct(row.mean_insertion), minutes(row.mean_time),
                      ", ".join(notes)))
        nxt = rows[i + 1] if i + 1 < len(rows) else None
        same_next = nxt is not None and (nxt.channel, nxt.method) == (row.channel, row.method)
        if row.paper is not None and not same_next:
            p = row.paper
            lines.append((row.channel, f"{row.method} (paper)", "10",
                          *map(str, p.alignment), *map(str, p.insertion),
                          "", "", "~" + minutes(p.time_s), f"paper trials {p.trials}"))
    return lines


def is_paper_line(line: Sequence[str]) -> bool:
    return line[1].endswith("(paper)")


def to_markdown(rows: Sequence[Row], agreement: Agreement | None = None) -> str:
    out = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    for line in table_lines(rows):
        cells = list(line)
        if is_paper_line(line):
            cells = [f"*{c}*" if c else c for c in cells]
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    out.append("A = alignment, I = insertion: trials per quartile bin; time = mean backend "
               "time per trial (m:ss); the paper's times are its stated typical durations.")
    if agreement is not None:
        out.append("")
        out.append(agreement_text(agreement))
    return "\n".join(out) + "\n"


def agreement_text(a: Agreement) -> str:
    return (f"Vision scores vs twin ground truth over {a.n} trials: alignment mean absolute "
            f"difference {a.alignment_mad:.3f}, same bin in {a.alignment_bins_agree:.0%}; "
            f"insertion mean absolute difference {a.insertion_mad:.3f}, same bin in "
            f"{a.insertion_bins_agree:.0%}.")


def to_rich(rows: Sequence[Row], title: str) -> object:
    from rich.table import Table

    table = Table(title=title, show_lines=False)
    for i, name in enumerate(HEADER):
        header = name.replace(" ", "\n", 1).replace("%", "")
        table.add_column(header, justify="right" if 2 <= i < len(HEADER) - 1 else "left",
                         no_wrap=i in (0, 1))
    previous_channel = None
    for line in table_lines(rows):
        if previous_channel is not None and line[0] != previous_channel:
            table.add_section()
        shown = (line[0] if line[0] != previous_channel else "", *line[1:])
        previous_channel = line[0]
        style = "dim italic" if is_paper_line(line) else None
        table.add_row(*shown, style=style)
    return table


def check_plot_path(path: Path) -> None:
    """Refuse a plot path whose folder does not exist (a typo must not create folders)."""
    from bt_gasket.errors import ConfigError

    if not path.parent.is_dir():
        raise ConfigError(f"--plot {path}: no folder {path.parent}; create it first")
    if path.is_dir():
        raise ConfigError(f"--plot {path}: is a folder, not a file")


def plot(rows: Sequence[Row], path: Path) -> None:
    """Stacked bars of the four bins, the twin's row above the paper's, for a quick look."""
    check_plot_path(path)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    entries: list[tuple[str, Sequence[int], Sequence[int], bool]] = []
    for line in table_lines(rows):
        is_paper = is_paper_line(line)
        entries.append((f"{line[0]} · {line[1]}", [int(x) for x in line[3:7]],
                        [int(x) for x in line[7:11]], is_paper))
    colours = ("#d73027", "#fc8d59", "#91bfdb", "#1a9850")
    height = max(2.5, 0.32 * len(entries) + 1.2)
    fig, axes = plt.subplots(1, 2, figsize=(13, height), sharey=True)
    ys = list(range(len(entries)))[::-1]
    columns = [e[1] for e in entries], [e[2] for e in entries]
    for ax, column, title in ((axes[0], columns[0], "Alignment"),
                              (axes[1], columns[1], "Insertion")):
        for y, entry, counts in zip(ys, entries, column, strict=True):
            total = sum(counts) or 1
            left = 0.0
            for k, count in enumerate(counts):
                share = count / total
                ax.barh(y, share, left=left, color=colours[k],
                        alpha=0.55 if entry[3] else 1.0, hatch="//" if entry[3] else None,
                        edgecolor="white")
                if count:
                    ax.text(left + share / 2, y, str(count), ha="center", va="center",
                            fontsize=7)
                left += share
        ax.set_title(title)
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of trials")
    axes[0].set_yticks(ys, [e[0] for e in entries], fontsize=7)
    handles = [Rectangle((0, 0), 1, 1, color=c) for c in colours]
    fig.legend(handles, BIN_LABELS, loc="upper center", ncol=4, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=130)
    plt.close(fig)
