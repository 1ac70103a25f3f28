"""Run every benchmark of the project and print its figures.

Each ``benchmarks/bench_*.py`` defines ``run(quick: bool = False) -> dict[str, object]``
returning its figures (numbers with units in the key names, and any ratio to a baseline measured
in the same run). ``python benchmarks/run.py [--json] [--only NAME] [--quick]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(path: Path) -> object:
    spec = importlib.util.spec_from_file_location(path.stem, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load benchmark {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", action="append", default=[], help="run only these (repeatable)")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, for a smoke run")
    args = parser.parse_args()
    results: dict[str, object] = {}
    for path in sorted(HERE.glob("bench_*.py")):
        name = path.stem.removeprefix("bench_")
        if args.only and name not in args.only:
            continue
        module = _load(path)
        started = time.perf_counter()
        figures = module.run(quick=args.quick)  # type: ignore[attr-defined]
        figures["benchmark_wall_s"] = round(time.perf_counter() - started, 3)
        results[name] = figures
        if not args.json:
            print(f"== {name}")
            for key, value in figures.items():
                print(f"   {key}: {value}")
    if args.json:
        print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
