#!/usr/bin/env python3
"""Regenerate the example solver comparison report in docs/example_report/.

    python scripts/make_example_report.py [--targets N] [--seed S]

Runs ``ikpose compare`` on the bundled skeleton (assets/asf/ikpose_humanoid.asf) with every
registered solver. Every number and figure in the report is computed by that run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ikpose.cli.main import main as ikpose_main
from ikpose.formats.resources import default_skeleton_path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "docs" / "example_report"))
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for old in list(out.glob("*.png")) + [out / n for n in ("report.md", "report.html", "results.json")]:
        if old.exists():
            old.unlink()
    rc = ikpose_main(["compare", str(default_skeleton_path()), "--targets", str(a.targets), "--seed", str(a.seed),
                      "--out", str(out)])
    total = sum(p.stat().st_size for p in out.iterdir())
    print(f"{out}: {total / 1e6:.2f} MB", file=sys.stderr)
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
