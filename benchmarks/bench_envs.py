"""Environment throughput of both families against their peers, in one run.

MPE: our PettingZoo parallel env and ``vector_env`` at B = 1, 64, 1024 against mpe2's
newest ``simple_spread`` / ``simple_tag``. Multi-agent MuJoCo: our parallel env against
Gymnasium-Robotics' ``mamujoco_v1`` and raw ``mujoco.mj_step`` on the same model, and
``vector_env`` against a single env. Every number is a median of ``--repeats`` timed runs.

Run from the repository root: ``python -m benchmarks.bench_envs [--family mpe|mamujoco]``
(``--smoke``: one short run of every number, to check that the script works).
"""

from __future__ import annotations

import argparse

from benchmarks import envs_mamujoco, envs_mpe
from benchmarks.timing import SMOKE_HELP, SMOKE_SCALE, print_table

FAMILIES = {"mpe": envs_mpe, "mamujoco": envs_mamujoco}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=sorted(FAMILIES), help="only this family")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per number")
    parser.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = parser.parse_args()
    repeats, scale = (1, SMOKE_SCALE) if args.smoke else (args.repeats, 1.0)
    for name, module in FAMILIES.items():
        if args.family in (None, name):
            print(f"\n{name}")
            print_table(module.HEADER, module.rows(repeats, scale))


if __name__ == "__main__":
    main()
