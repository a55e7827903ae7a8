"""Fuzz the results store and `bt-gasket table` with random, corrupt, NaN and out-of-range
records, torn last lines and a huge file: never a traceback, a clean exit, no valid record lost.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_gasket.cli import build_parser, main
from bt_gasket.errors import BtGasketError
from bt_gasket.trials.records import ResultsFile, TrialRecord

TREES = ("binary_plus", "unidirectional", "binary")
CHANNELS = ("straight", "curved", "trapezoid")


TEMPLATE = TrialRecord(
    key="t/c/0", fingerprint="f", tree="t", tree_path="t.yaml", channel="c", seed=0,
    time_limit=600.0, period=0.02, status="FAILURE", backend_time=100.0, wall_time=10.0,
).model_dump(mode="json")


def valid(tree: str, channel: str, seed: int, align: float, ins: float) -> dict:
    return {**TEMPLATE, "key": f"{tree}/{channel}/{seed}", "tree": tree,
            "tree_path": f"{tree}.yaml", "channel": channel, "seed": seed,
            "alignment": align, "insertion": ins}


shares = st.floats(0.0, 1.0)
good = st.builds(valid, st.sampled_from(TREES), st.sampled_from(CHANNELS),
                 st.integers(0, 20), shares, shares)
impossible = st.one_of(st.just(math.nan), st.just(math.inf), st.just(-math.inf),
                       st.floats(max_value=-1e-9), st.floats(min_value=1.000001))


@st.composite
def bad(draw: st.DrawFn) -> str:
    kind = draw(st.sampled_from(("share", "field", "bytes", "json", "truncated")))
    if kind == "share":
        rec = draw(good)
        rec[draw(st.sampled_from(("alignment", "insertion", "coverage")))] = draw(impossible)
        return json.dumps(rec)
    if kind == "field":
        rec = draw(good)
        rec.pop(draw(st.sampled_from(("key", "seed", "tree", "time_limit"))))
        return json.dumps(rec)
    if kind == "bytes":
        return draw(st.binary(max_size=60)).decode("latin-1").replace("\n", " ")
    if kind == "json":
        return json.dumps(draw(st.one_of(st.integers(), st.lists(st.integers()), st.text())))
    text = json.dumps(draw(good))
    return text[: draw(st.integers(1, len(text) - 1))]


lines = st.lists(st.one_of(good.map(json.dumps), bad()), max_size=8)


PARSER = build_parser()


def run_table(folder: Path, *, whole_cli: bool = False) -> tuple[int, str, str]:
    """`bt-gasket table FOLDER --format json`: by default the command's own handler with the
    CLI's parser built once (fast enough for a thousand cases, and stricter than the CLI:
    any exception other than bt-gasket's one-line errors fails the test)."""
    out, err = io.StringIO(), io.StringIO()
    argv = ["table", str(folder), "--format", "json"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        if whole_cli:
            code = main(argv)
        else:
            args = PARSER.parse_args(argv)
            try:
                code = int(args.func(args) or 0)
            except BtGasketError as exc:
                print(f"bt-gasket: {exc}", file=err)
                code = exc.exit_code
    return code, out.getvalue(), err.getvalue()


def expected_latest(raw: list[str]) -> dict[str, dict]:
    latest: dict[str, dict] = {}
    for line in raw:
        try:
            rec = json.loads(line)
            TrialRecord.model_validate(rec)
        except Exception:
            continue
        latest[rec["key"]] = rec
    return latest


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=lines, torn=st.one_of(st.none(), good.map(json.dumps)), cut=st.floats(0.05, 0.95))
def test_any_records_file_gives_a_table_or_one_line_and_keeps_every_valid_record(
        body: list[str], torn: str | None, cut: float) -> None:
    with tempfile.TemporaryDirectory(prefix="bt-gasket-fuzz-") as tmp:
        folder = Path(tmp)
        text = "".join(line + "\n" for line in body)
        if torn is not None:  # a driver killed mid-write: the last line cut short
            text += torn[: max(1, int(len(torn) * cut))]
        (folder / "trials.jsonl").write_text(text)
        latest = expected_latest(body)
        loaded = {r.key: r for r in ResultsFile(folder).load(warn=False)}
        assert set(loaded) == set(latest)
        for key, rec in latest.items():
            assert loaded[key].alignment == rec["alignment"]
        code, out, err = run_table(folder)
        assert "Traceback" not in err
        if latest:
            assert code == 0, err
            rows = json.loads(out)["rows"]
            assert sum(r["n"] for r in rows) == len(latest)
            assert sum(sum(r["insertion"]) for r in rows) == len(latest)
        else:
            assert code == 2
            said = err.strip().splitlines()
            assert said[-1].startswith("bt-gasket: no trial records in")
            assert len(said) <= 2  # the one error, after the count of skipped records


def test_a_huge_file_with_bad_lines_among_good_ones_loses_no_valid_record(tmp_path: Path) -> None:
    good_lines = [json.dumps(valid(TREES[i % 3], CHANNELS[i % 3], i, 0.5, (i % 4) / 4))
                  for i in range(20_000)]
    mixed = []
    for i, line in enumerate(good_lines):
        mixed.append(line)
        if i % 100 == 0:
            mixed.append('{"key": "x", "alignment": NaN}')
    (tmp_path / "trials.jsonl").write_text("\n".join(mixed) + "\n" + good_lines[0][:40])
    code, out, err = run_table(tmp_path, whole_cli=True)
    assert code == 0, err
    assert sum(r["n"] for r in json.loads(out)["rows"]) == 20_000
    assert "skipped 200 bad record(s)" in err and len(err.strip().splitlines()) == 1
