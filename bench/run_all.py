"""Run every benchmark module ``bench/bench_*.py`` and print one table.

Usage, from the repository root::

    python bench/run_all.py                 # every module
    python bench/run_all.py plane sim       # modules whose name contains one of the words
    python bench/run_all.py --json out.json # also write the rows as JSON

Each module provides ``run() -> list[dict]``, one dict per measurement with the keys
``name``, ``value``, ``unit`` and, optionally, ``baseline`` (a number or a description),
``baseline_value``, ``ratio`` (value / baseline) and ``target``. A target is a number (an
upper bound of the value) or a text such as ``'< 100'`` (on the value) or ``'ratio <= 20'``;
a row may also give ``pass`` (bool) itself. A module that fails to import or run is shown as
an error row and the others still run. Benchmarks report, they do not gate: the exit code is
0 unless the command line is wrong.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import importlib.util
import json
import math
import operator
from pathlib import Path
import re
import sys
import time
import traceback
from typing import Any

BENCH_DIR = Path(__file__).resolve().parent
ROOT = BENCH_DIR.parent

_OPS = {'<=': operator.le, '<': operator.lt, '>=': operator.ge, '>': operator.gt,
        '==': operator.eq}
_TARGET = re.compile(r'^\s*(value|ratio)?\s*(<=|>=|==|<|>)\s*([-+]?[0-9.]+(?:[eE][-+]?\d+)?)')


def discover(words: Sequence[str] = ()) -> list[Path]:
    """Benchmark modules in ``bench/``, sorted; only those matching a word if any are given."""
    paths = sorted(BENCH_DIR.glob('bench_*.py'))
    if words:
        paths = [p for p in paths if any(w in p.stem for w in words)]
    return paths


def run_module(path: Path) -> list[dict[str, Any]]:
    """Import one module and return its rows, or one error row if it fails."""
    start = time.perf_counter()
    try:
        spec = importlib.util.spec_from_file_location(path.stem, path)
        if spec is None or spec.loader is None:
            raise ImportError(f'cannot load {path}')
        module = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = module
        spec.loader.exec_module(module)
        rows = module.run()
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise TypeError(f'run() returned {type(rows).__name__}, expected a list of dicts')
    except Exception as exc:  # a failing benchmark must not stop the others
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return [{'name': path.stem, 'error': detail}]
    elapsed = time.perf_counter() - start
    for row in rows:
        row.setdefault('module', path.stem)
        row.setdefault('module_time_s', elapsed)
    return rows


def verdict(row: dict[str, Any]) -> bool | None:
    """Whether a row meets its target (None: no target or not checkable)."""
    if 'error' in row:
        return False
    if isinstance(row.get('pass'), bool):
        return row['pass']
    target = row.get('target')
    if target is None or target == '':
        return None
    try:
        if isinstance(target, (int, float)) and not isinstance(target, bool):
            return float(row['value']) <= float(target)
        match = _TARGET.match(str(target))
        if match is None:
            return None
        field, op, bound = match.groups()
        value = float(row[field or 'value'])
    except (KeyError, TypeError, ValueError):
        return None
    if not math.isfinite(value):
        return False
    return _OPS[op](value, float(bound))


def _fmt(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, float)):
        return f'{value:.4g}'
    return str(value)


def format_table(rows: list[dict[str, Any]]) -> str:
    """One line per row, aligned, with a mark: ``ok``, ``MISS``, ``ERROR`` or blank."""
    header = ('name', 'value', 'unit', 'baseline', 'ratio', 'target', '')
    lines = []
    notes = []
    for row in rows:
        if 'error' in row:
            lines.append((row['name'], 'ERROR', '', '', '', '', 'ERROR'))
            notes.append(f"{row['name']}: {row['error']}")
            continue
        baseline = row.get('baseline')
        if 'baseline_value' in row:
            shown = _fmt(row['baseline_value'])
            if isinstance(baseline, str) and baseline:
                notes.append(f"{row.get('name', '?')}: baseline = {baseline}")
        else:
            shown = _fmt(baseline)
        ok = verdict(row)
        mark = '' if ok is None else ('ok' if ok else 'MISS')
        lines.append((_fmt(row.get('name', '?')), _fmt(row.get('value')),
                      _fmt(row.get('unit')), shown, _fmt(row.get('ratio')),
                      _fmt(row.get('target')), mark))
    widths = [max(len(str(c)) for c in col) for col in zip(header, *lines, strict=True)]
    out = ['  '.join(str(c).ljust(w) for c, w in zip(line, widths, strict=True)).rstrip()
           for line in (header, *lines)]
    out.insert(1, '  '.join('-' * w for w in widths))
    if notes:
        out.append('')
        out.extend(notes)
    return '\n'.join(out)


def print_report(rows: list[dict[str, Any]], details: str, json_path: str | None) -> None:
    """Print the rows as a table, then ``details``; write the rows to ``json_path`` if given."""
    print(format_table(rows))
    print()
    print(details)
    if json_path:
        Path(json_path).write_text(json.dumps(rows, indent=2, default=str) + '\n')


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmarks, print the table; return 0 (benchmarks never fail the run)."""
    parser = argparse.ArgumentParser(description='Run the bench/bench_*.py benchmarks.')
    parser.add_argument('words', nargs='*', help='run only modules whose name contains one')
    parser.add_argument('--json', metavar='FILE', help='also write every row to FILE as JSON')
    args = parser.parse_args(argv)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    paths = discover(args.words)
    if not paths:
        print(f'no benchmark module bench_*.py matches {args.words}', file=sys.stderr)
        return 0
    rows: list[dict[str, Any]] = []
    for path in paths:
        print(f'running {path.name} ...', file=sys.stderr, flush=True)
        rows.extend(run_module(path))
    print(format_table(rows))
    if args.json:
        for row in rows:
            row['pass'] = verdict(row)
        Path(args.json).write_text(json.dumps(rows, indent=2, default=str) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
