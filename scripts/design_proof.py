"""The proof of docs/design.md: two design searches, then MuJoCo on the same random starts.

1. ``grasp-state-design`` on Table 1's set 2 (a, b, c, psi within +-50 %, point contact,
   no spring; objectives stable share and transmission angle) and on a tendon finger with a
   spring (``config/tendon_spring.yaml``: r2/r1, stiffness, rest angle; objectives stable
   share and mean f2), 300 designs each, seed 1, ``--jobs 2``;
2. for each, the baseline and the best design on the same random distal-only starts
   (:func:`~grasp_state_monitor.design.proof.random_starts`, seed 7) in the independent
   MuJoCo finger (:func:`~grasp_state_monitor.design.proof.loss_check`), against the loss
   rate the plane predicts at those starts;
3. prints the Markdown tables of docs/design.md and writes its figures
   (``docs/design_set2.png``, ``docs/design_tendon.png``: the searches' design.png;
   ``docs/design_proof.png``: the starts on the planes, marked by MuJoCo's outcome).

Run: ``.venv/bin/python scripts/design_proof.py [--starts N] [--out DIR]`` (~2 min
of searches and ~1 min of MuJoCo on 2 cores for 150 starts).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import sys
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SEARCHES = {
    'set2': ('config/set2.yaml', ['model.transmission.a=0.3333:1.0',
                                  'model.transmission.b=0.5:1.5',
                                  'model.transmission.c=0.1667:0.5',
                                  'model.transmission.psi=0.7854:2.3562'],
             ['stable', 'transmission_angle']),
    'tendon': ('config/tendon_spring.yaml', ['model.transmission.r2=0.4:1.0',
                                             'model.spring.stiffness=0:0.3',
                                             'model.spring.rest_angle=-1:1.5'],
               ['stable', 'f2_mean']),
}


def search(name: str, out: Path) -> dict[str, Any]:
    """Run one search of :data:`SEARCHES` into ``out / name``; return its summary."""
    from grasp_state_monitor.cli.design import main

    config, vary, objectives = SEARCHES[name]
    argv = ['--config', str(ROOT / config), '--budget', '300', '--seed', '1', '--jobs', '2',
            '--out', str(out / name), '--no-progress']
    for v in vary:
        argv += ['--vary', v]
    for o in objectives:
        argv += ['--objective', o]
    start = time.perf_counter()
    if main(argv) != 0:
        sys.exit(f'the {name} search failed')
    print(f'{name}: search {time.perf_counter() - start:.1f} s', file=sys.stderr)
    return dict(json.loads((out / name / 'summary.json').read_text()))


def check(name: str, out: Path, starts_count: int) -> dict[str, Any]:
    """Return the MuJoCo and plane loss rates of the baseline and the best design of a search."""
    from grasp_state_monitor.design.proof import loss_check, random_starts
    from grasp_state_monitor.supervision.parameters import config_from_files

    base = config_from_files([str(ROOT / SEARCHES[name][0])]).monitor.fingers[0]
    best = config_from_files([str(out / name / 'best.yaml')]).monitor.fingers[0]
    starts = random_starts(starts_count, 7, (base.finger.theta2_min, base.finger.theta2_max))
    start = time.perf_counter()
    result = {label: loss_check(s, starts, jobs=2) for label, s in
              (('baseline', base), ('best', best))}
    print(f'{name}: MuJoCo {time.perf_counter() - start:.1f} s', file=sys.stderr)
    return result


def _rate(r: Any) -> str:
    return (f'{r.lost}/{r.decided} = {r.rate:.3f} [{r.low:.3f}, {r.high:.3f}]'
            + (f', {r.undecided} undecided' if r.undecided else ''))


def table(name: str, result: dict[str, Any]) -> str:
    """Return the Markdown rows of one finger's proof."""
    rows = []
    for label, r in result.items():
        agree = sum(1 for _, _, p, s in r['outcomes']
                    if (p.startswith('STABLE')) == (s is not None and s.startswith('STABLE')))
        rows.append(f"| {name} {label} | {_rate(r['predicted'])} | {_rate(r['mujoco'])} | "
                    f"{agree}/{len(r['outcomes'])} |")
    return '\n'.join(rows)


def main() -> int:
    """Run the searches and the proof; print the tables; write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--starts', type=int, default=150)
    parser.add_argument('--out', type=Path, default=Path('design_proof_out'))
    args = parser.parse_args()
    from grasp_state_monitor.viz.design_plot import write_proof_figure

    lines = ['| design | plane: lost / starts [95 %] | MuJoCo: lost / decided [95 %] | '
             'outcome agrees |', '|---|---|---|---|']
    panels = []
    for name in SEARCHES:
        summary = search(name, args.out)
        print(json.dumps({k: summary[k] for k in ('baseline', 'best')}, indent=1))
        shutil.copy(args.out / name / 'design.png', ROOT / 'docs' / f'design_{name}.png')
        result = check(name, args.out, args.starts)
        lines.append(table(name, result))
        panels += [(f'{name} {label}', r['outcomes']) for label, r in result.items()]
    print('\n'.join(lines))
    write_proof_figure(panels, ROOT / 'docs' / 'design_proof.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
