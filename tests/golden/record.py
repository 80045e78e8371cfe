"""Record the golden outputs: ``python tests/golden/record.py [CASE ...]``.

Run with the optional extras installed to record their cases too (the continuum cases
need a Python 3.12 environment with the continuum extra); a case whose extra is missing
is left as it was. Recording is for a deliberate change of the outputs only: the point
of the golden set is that a refactor leaves every number as it was.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parents[1] / "src")]

from cases import CASES, EXTRA  # noqa: E402
from runner import available, run_case  # noqa: E402


def main(names) -> int:
    store = HERE / "outputs.json"
    outputs = json.loads(store.read_text()) if store.exists() else {}
    for name in names or CASES:
        extra = EXTRA.get(name)
        if extra and not available(extra):
            print(f"skip {name}: needs the {extra} extra", file=sys.stderr)
            continue
        print(f"record {name}", file=sys.stderr)
        outputs[name] = run_case(name)
    ordered = {k: outputs[k] for k in CASES if k in outputs}
    store.write_text(json.dumps(ordered, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
