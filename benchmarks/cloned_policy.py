"""Rebuild the cloned policy (the distilled one before PPO fine-tunes it) of a training run made
before ``ocnet train`` kept it as ``cloned.zip``, so that what fine-tuning added can be measured:
``ocnet evaluate --policy OUT --against none`` beside the run's ``policy.zip``.

    python benchmarks/cloned_policy.py runs/train-table1 --out runs/train-table1-cloned.zip

The rebuild repeats the run's seeded initialisation and behaviour cloning on its expert log and is
refused unless the cloning's final losses equal the run's ``pretrain.json`` exactly. Prints one JSON
object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ocnet.errors import refusals


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="the run directory of a distilled `ocnet train`")
    ap.add_argument("--out", type=Path, required=True, help="where to write the cloned policy (.zip)")
    args = ap.parse_args()
    from ocnet.solvers.rl.distil import rebuild_cloned

    with refusals("cloned_policy"):
        print(json.dumps(rebuild_cloned(args.run, args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
