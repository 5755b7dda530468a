"""Shared by the benchmark scripts: call timing and the results file the READMEs cite."""
from __future__ import annotations

import json
import time
import timeit
from pathlib import Path
from typing import Any, Callable


def best_us(fn: Callable[[], Any], number: int, repeat: int,
            timer: Callable[[], float] = time.perf_counter) -> float:
    """Best-of-`repeat` mean time of one call of `fn` over `number` calls [us]."""
    return min(timeit.repeat(fn, number=number, repeat=repeat, timer=timer)) / number * 1e6


def write_results(path: str | Path, results: dict) -> None:
    """Write `results` as indented JSON to `path` (folders created) and say where."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=2) + '\n', encoding='utf-8')
    print(f'wrote {path}')
