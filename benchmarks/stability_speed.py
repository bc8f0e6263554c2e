"""Time of the stability analysis per gait, before and after the event-aware path, in one
process (issue 22's first part): the old analysis (central differences of the simulator at
touch-down, eight steps simulated, plus the touch-down map's CasADi sensitivities) against
``stability.stability`` (exact VP mode: the apex map's event-aware sensitivities alone, no
re-simulation), and their agreement with the finite differences.

    python benchmarks/stability_speed.py [--repeats 7]

Writes benchmarks/results/stability_speed.json. Best of ``--repeats`` per gait (the machine is
shared: the minimum is the least disturbed run); the CasADi maps are built once before timing.
The reference workload of ``run.py`` at the start and the end says how fast the machine ran.
"""

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.run import reference_workload_ms  # noqa: E402
from tests.conftest import problem  # noqa: E402
from tslip_opt.api import solve  # noqa: E402
from tslip_opt.model import structure_of  # noqa: E402
from tslip_opt.stability import (  # noqa: E402
    SECTION,
    check_sensitivities,
    jacobian_fd,
    jacobian_sensitivity,
    stability,
)
from tslip_opt.verify import torque_law  # noqa: E402

CASES = {
    "vpa_4": (4.0, 0.4, "body"),
    "vpa_10": (10.0, 0.4, "body"),
    "vpb_6": (6.0, -0.4, "world"),
    "vpb_8": (8.0, -0.2, "world"),
}


def old_analysis(sol, law):
    """The analysis before: touch-down finite differences and the touch-down sensitivities."""
    z = sol.touchdown_state[list(SECTION)]
    jacobian_fd(z, sol.params, law, check=False)
    jacobian_sensitivity(
        z, sol.phases, sol.params, structure_of(sol.problem), sol.raw.iterate.takeoff
    )


def best_ms(fn, sol, law, repeats):
    """The least disturbed of ``repeats`` runs of ``fn(sol, law)``, ms."""
    fn(sol, law)  # builds the CasADi maps (cached per structure)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(sol, law)
        times.append(time.perf_counter() - t)
    return 1e3 * min(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rows, reference = [], {"start": reference_workload_ms()}
    for name, case in CASES.items():
        sol = solve(problem(*case, analysis={"stability": False}))
        assert sol.success, sol.message
        law = torque_law(sol)
        check = check_sensitivities(sol, law)
        rows.append(
            {
                "case": name,
                "old_ms": best_ms(old_analysis, sol, law, args.repeats),
                "new_ms": best_ms(stability, sol, law, args.repeats),
                **check,
            }
        )
        print(json.dumps(rows[-1]))
    reference["end"] = reference_workload_ms()  # the machine's speed (benchmarks/run.py)
    summary = {
        "reference_workload_ms": reference,
        "median_old_ms": float(np.median([r["old_ms"] for r in rows])),
        "median_new_ms": float(np.median([r["new_ms"] for r in rows])),
        "max_fd_difference": max(
            max(r["touchdown_difference"], r["apex_difference"]) for r in rows
        ),
    }
    print(json.dumps(summary))
    out = ROOT / "benchmarks" / "results" / "stability_speed.json"
    out.write_text(json.dumps({"repeats": args.repeats, "rows": rows, **summary}, indent=2))


if __name__ == "__main__":
    main()
