"""Inferred skips of infeasible regions (``skips`` of a sweep file): a case the continuation
reaches only from grid neighbours without a gait (no solved neighbour to start from, at least one
that failed or was skipped), and whose own local verdict says it has none, is not solved but
labelled ``skipped (inferred)``. The verdict (``strategy.local_verdict``): with every take-off
guard, least-squares fits of the gait constraints (``least_violation``: projected
Levenberg-Marquardt on the constraint violation, a few Jacobians) started at a failed
neighbour's last iterate and at the built-in guess reach no root, and one ends at a point of
local infeasibility of this case (a
stationary point of the violation, the violation well above the solver's tolerance), the kind of
verdict IPOPT's restoration phase gives, at a tenth of its cost. A fit that reaches a root has
the case solved from it; one without a verdict, the case solved in full. Infeasibility verdicts
are local and branches can be disconnected, so a seeded random sample of the skips
(``skips.audit_fraction``) is fully solved as an audit, and an audited skip that certifies is
counted and printed as a wrong inference (the continuation then goes on from its gait). A case
with a solved neighbour is always solved: the edge of a region without gaits is never inferred.
On by default in sweeps of 200 cases or more (``skips.infer: auto``): on the whole atlas every
one of the 113 would-be skips, each audited, had no gait (benchmarks/README.md). The records and
the line on a run; CasADi-free."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .statuses import Status

SKIP_NAME = "skipped.json"  # a skipped case's record (its row in the summaries)
AUDIT_NAME = "audit.json"  # beside the result of an audited skip: what the audit found
CONFIRMED, WRONG = "confirmed", "wrong inference"  # an audit's findings (column ``skip_audit``)


@dataclass(frozen=True)
class Skips:
    """Whether a run infers skips, and which skipped cases it audits (a fraction, drawn by a
    hash of the seed and the case id: the same cases whatever the order or the workers)."""

    infer: bool = False
    audit_fraction: float = 0.0
    seed: int = 0

    def audited(self, case_id: str) -> bool:
        """Is a skip of this case audited by a full solve?"""
        digest = hashlib.sha256(f"{self.seed}:{case_id}".encode()).digest()
        return int.from_bytes(digest[:8], "big") / 2**64 < self.audit_fraction


NO_SKIPS = Skips()  # every case solved


def skips_of(sweep) -> Skips:
    """The ``Skips`` of a sweep (``skips`` of its file; ``infer: auto`` by its size)."""
    spec = sweep.spec.skips
    return Skips(sweep.infer_skips, spec.audit_fraction, spec.seed)


def skip_record(case, failed_neighbours: list, fits: dict, verdict_time_s: float) -> dict:
    """The ``skipped.json`` of a case skipped by inference: what the inference rests on (the
    edge neighbours, and per take-off guard each least-violation fit: its start, the largest
    constraint violation and projected gradient at its last point, its steps)."""
    said = "; ".join(
        f"{guard} from {start}: {fit['verdict']}, "
        f"largest violation {fit['largest_violation']:.2e}"
        for guard, guard_fits in fits.items()
        for start, fit in guard_fits
    )
    return {
        "status": Status.SKIPPED.value,
        "message": (
            f"not solved: inferred from grid neighbours without a gait "
            f"({', '.join(failed_neighbours)}) and from least-squares fits of the gait "
            f"constraints with each take-off guard, started at a neighbour's last iterate and "
            f"at the default guess (which was tried): none reached a gait, and each guard's "
            f"ended at a point of local infeasibility (a stationary point of the constraint "
            f"violation, not a gait) ({said}); "
            f"`skips: {{infer: false}}` solves every case"
        ),
        "problem_digest": case.digest,
        "tslip_opt_version": __version__,
        "inference": {
            "failed_neighbours": list(failed_neighbours),
            "verdict": "local infeasibility (least-violation fits, every take-off guard, from "
            "a neighbour's last iterate and from the default guess)",
            "fits": {
                guard: [{"start": start, **fit} for start, fit in guard_fits]
                for guard, guard_fits in fits.items()
            },
            "verdict_time_s": verdict_time_s,
        },
    }


def audit_record(status: str) -> dict:
    """The ``audit.json`` of an audited skip whose full solve ended with ``status``."""
    return {"inferred_skip": True, "skip_audit": WRONG if status == Status.SUCCESS else CONFIRMED}


def skip_lines(results: list[dict]) -> list[str]:
    """What a run's inferred skips were (nothing when it inferred none): counts, then each
    wrong inference (an audited skip that certified a gait)."""
    skipped = sum(r["status"] == Status.SKIPPED for r in results)
    audits = [r for r in results if r.get("skip_audit")]
    if not skipped and not audits:
        return []
    wrong = [r["case_id"] for r in audits if r["skip_audit"] == WRONG]
    lines = [
        f"inferred skips: {skipped} cases skipped (inferred), {len(audits)} more audited by a "
        f"full solve: {len(audits) - len(wrong)} confirmed without a gait, {len(wrong)} wrong "
        f"inferences"
    ]
    return lines + [
        f"  wrong inference: {c} would have been skipped, and its audit certified a gait"
        for c in wrong
    ]


def read_audit(folder: Path) -> dict:
    """The ``skip_audit`` column of a case folder ({} when the case was no audited skip)."""
    import json

    try:
        return {"skip_audit": json.loads((Path(folder) / AUDIT_NAME).read_text())["skip_audit"]}
    except (OSError, ValueError, KeyError, TypeError):
        return {}
