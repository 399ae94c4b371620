"""The folder runner: one kind of work (clean, export, fk) over every clip of a folder.

- **What**: every ``.amc`` and ``.bvh`` under the input folder (sorted, subfolders kept in
  the output); an AMC finds its skeleton by CMU's naming beside it (``NN_MM.amc`` ->
  ``NN.asf``; an AMC not named so takes the one ``.asf`` of its folder) or takes
  ``skeleton``; a BVH is self-contained.
- **Resumable**: an output that exists is a clip done earlier and is skipped (outputs are
  written atomically, so one that exists is whole); its row comes from the last summary.
- **Where**: local processes, one per core (``concurrent.futures.ProcessPoolExecutor``; each
  runs its batches on one thread), or a Dask cluster (``scheduler="tcp://HOST:8786"``, the
  optional ``distributed`` package). The tasks are the same functions
  (:func:`ikpose.jobs.clip_tasks.run_item`), so the outputs are the same bytes.
- **Report**: a progress bar, ``summary.csv`` in the output folder (per clip: frames,
  contacts, sliding before and after, time, status or the error) and the rows for ``--json``.
  A bad file is a row with its error; the batch goes on.
"""

from __future__ import annotations

import csv
import io
import os
import re
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from ikpose.errors import UsageError
from ikpose.formats.textio import atomic_write_text
from ikpose.jobs.clip_tasks import KINDS, Item, run_item
from ikpose.jobs.progress import Progress

SUMMARY = "summary.csv"
COLUMNS = ("file", "output", "frames", "contacts", "sliding_before_mm", "sliding_after_mm", "time_s", "status",
           "error")
_CMU = re.compile(r"^(?P<subject>[^_]+)_[^_]+\.amc$", re.IGNORECASE)


@dataclass
class FolderResult:
    """The rows (sorted by file), the summary's path, the wall time and how the work ran."""

    rows: list
    summary: Path
    seconds: float
    where: str
    stages: dict = field(default_factory=dict)

    def counts(self) -> dict:
        c = {"ok": 0, "skipped": 0, "error": 0}
        for r in self.rows:
            c[r["status"]] = c.get(r["status"], 0) + 1
        return c

    def json(self) -> dict:
        done = [r for r in self.rows if r["status"] == "ok"]
        return {"files": len(self.rows), **self.counts(), "frames": sum(int(r["frames"] or 0) for r in done),
                "seconds": round(self.seconds, 3), "where": self.where, "summary": str(self.summary),
                "stages_ms": {k: round(v, 1) for k, v in self.stages.items()},
                "rows": [{k: r.get(k) for k in COLUMNS} for r in self.rows]}


def skeleton_for(amc: Path, given: Path | None) -> tuple[str | None, str | None]:
    """``(asf path, None)`` for an AMC, or ``(None, why not)``: ``given``, else CMU's
    ``NN_MM.amc`` -> ``NN.asf`` beside it, else the one ``.asf`` of its folder."""
    if given is not None:
        return str(given), None
    m = _CMU.match(amc.name)
    if m:  # CMU's naming says whose clip it is: that skeleton or none (never a neighbour's)
        for cand in (amc.with_name(m["subject"] + ".asf"), amc.with_name(m["subject"] + ".ASF")):
            if cand.is_file():
                return str(cand), None
        return None, f"{amc}: no skeleton: {m['subject']}.asf is not beside it (or give --skeleton)"
    asfs = sorted(p for p in amc.parent.iterdir() if p.suffix.lower() == ".asf" and p.is_file())
    if len(asfs) == 1:
        return str(asfs[0]), None
    return None, (f"{amc}: no skeleton: {'no' if not asfs else 'more than one'} .asf beside it "
                  "(name clips NN_MM.amc beside NN.asf, or give --skeleton)")


def plan(kind: str, in_dir: Path, out_dir: Path, skeleton: Path | None = None) -> list[Item]:
    """The items of a folder run (see the module docstring), sorted by name."""
    if kind not in KINDS:
        raise UsageError(f"unknown folder task {kind!r}")
    in_dir, out_dir = Path(in_dir), Path(out_dir)
    if not in_dir.is_dir():
        raise UsageError(f"{in_dir} is not a folder")
    if out_dir.resolve() == in_dir.resolve():
        raise UsageError("--out must be another folder than the input (the clips would be overwritten)")
    items = []
    for path in sorted(p for p in in_dir.rglob("*") if p.suffix.lower() in (".amc", ".bvh") and p.is_file()):
        rel = path.relative_to(in_dir)
        if out_dir.resolve() in path.resolve().parents:
            continue  # the output folder inside the input one
        suffix = KINDS[kind] or path.suffix.lower()
        out = out_dir / rel.with_suffix(suffix)
        if path.suffix.lower() == ".bvh":
            items.append(Item(rel.as_posix(), str(path), None, str(out)))
        else:
            asf, why = skeleton_for(path, skeleton)
            items.append(Item(rel.as_posix(), str(path), asf, str(out), why))
    return items


def previous_rows(out_dir: Path) -> dict:
    """The rows of the last ``summary.csv`` in ``out_dir``, by file (empty if none)."""
    p = Path(out_dir) / SUMMARY
    if not p.is_file():
        return {}
    try:
        with open(p, newline="", encoding="utf-8") as f:
            return {r["file"]: _typed(r) for r in csv.DictReader(f) if r.get("file")}
    except (OSError, csv.Error, UnicodeDecodeError):
        return {}


def _typed(row: dict) -> dict:
    """A CSV row with its numbers as numbers again (empty: None; unreadable: None)."""
    out = dict(row)
    for k, kind in (("frames", int), ("contacts", int), ("sliding_before_mm", float), ("sliding_after_mm", float),
                    ("time_s", float)):
        try:
            out[k] = kind(row[k]) if row.get(k) not in (None, "") else None
        except ValueError:
            out[k] = None
    return out


def summary_csv(rows: list) -> str:
    """The summary table as CSV text (times to the millisecond)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        out = {k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS}
        if isinstance(r.get("time_s"), float):
            out["time_s"] = f"{r['time_s']:.3f}"
        w.writerow(out)
    return buf.getvalue()


def _local(kind: str, todo: list, options: dict, workers: int, on_done) -> None:
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_item, kind, item, options) for item in todo]
        for f in as_completed(futures):
            on_done(f.result())


def _dask(kind: str, todo: list, options: dict, scheduler: str, on_done) -> None:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise UsageError("--scheduler needs the 'distributed' package: pip install ikpose[cluster]") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc})") from None
    try:
        futures = [client.submit(run_item, kind, item, options, key=f"ikpose-{kind}-{i}-{item.name}", pure=False)
                   for i, item in enumerate(todo)]
        for f in dask_completed(futures):
            on_done(f.result())
    finally:
        client.close()


def default_workers() -> int:
    """One process per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def run_folder(kind: str, in_dir, out_dir, *, skeleton=None, options: dict | None = None, workers: int | None = None,
               scheduler: str | None = None, progress: bool = True, stream=None) -> FolderResult:
    """Run ``kind`` over the folder ``in_dir`` into ``out_dir`` (see the module docstring)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    items = plan(kind, Path(in_dir), out_dir, None if skeleton is None else Path(skeleton))
    out_dir.mkdir(parents=True, exist_ok=True)
    old = previous_rows(out_dir)
    rows, todo = {}, []
    for item in items:
        if os.path.isfile(item.output):
            prev = old.get(item.name, {})
            rows[item.name] = {**{k: prev.get(k) for k in COLUMNS}, "file": item.name,
                               "output": os.path.basename(item.output), "status": "skipped", "error": ""}
        else:
            todo.append(item)
    bar = Progress(len(items), label=f"ikpose {kind}", stream=stream, enabled=progress, unit="files")
    bar.update(len(rows))
    stages: dict = {}

    def on_done(row: dict) -> None:
        rows[row["file"]] = row
        for k, v in (row.pop("stages", None) or {}).items():
            stages[k] = stages.get(k, 0.0) + v
        bar.update(len(rows))

    opts = dict(options or {})
    if scheduler:
        where = f"dask {scheduler}"
        _dask(kind, todo, opts, scheduler, on_done)
    else:
        n = max(1, int(workers or default_workers()))
        where = f"{n} local process{'es' if n != 1 else ''}"
        if todo:
            _local(kind, todo, opts, min(n, len(todo)), on_done)
    ordered = [rows[item.name] for item in items]
    summary = out_dir / SUMMARY
    atomic_write_text(summary, summary_csv(ordered), fsync=False)
    result = FolderResult(ordered, summary, time.perf_counter() - t0, where, stages)
    c = result.counts()
    bar.finish(f"ikpose {kind}: {len(items)} files: {c['ok']} done, {c['skipped']} skipped (done earlier), "
               f"{c['error']} failed; summary in {summary}")
    return result
