"""The reproduction table: one row per quantitative statement of the paper (Drama &
Badri-Sproewitz, the claims of ``paper_claims``), its printed value, ours from a sweep's
certified gaits, a verdict and the paper's section; written as ``reproduction.json`` next to a
sweep report, with a Markdown/HTML table and the take-off branches of every case (CasADi-free).
Each row lists the values it used (case id, solution.json key, value), so that they can be
checked against ``tslip-opt show --json``.
"""

from __future__ import annotations

from .paper_claims import CLAIMS
from .reproduction_data import (
    AVIAN_DUTY_BAND,
    VERDICTS,
    branch_data,
    branch_table,
    hip_cot_definitions,
    objective_value,
    stance_averaged_cot,
)
from .results import read_sweep_rows

__all__ = [
    "AVIAN_DUTY_BAND",
    "VERDICTS",
    "branch_data",
    "hip_cot_definitions",
    "objective_value",
    "reproduction_blocks",
    "reproduction_rows",
    "side_by_side",
    "stance_averaged_cot",
    "write_reproduction",
]


def reproduction_rows(rows: list[dict], directory=None) -> list[dict]:
    """The reproduction table of a sweep's summary rows: claim, paper, ours, verdict, reason,
    section and the values used (case, solution.json key, value); the rows on other CoT
    definitions need the sweep's ``directory`` (its trajectories)."""
    data = branch_data(rows, directory)
    out = []
    for c in CLAIMS:
        o = c.check(data)
        out.append(
            {
                "key": c.key,
                "claim": c.claim,
                "paper": c.paper,
                "ours": o.ours,
                "verdict": o.verdict,
                "reason": o.reason,
                "section": c.section,
                "values": [{"case": cid, "key": k, "value": v} for cid, k, v in o.values],
            }
        )
    return out


def write_reproduction(rows: list[dict], path, directory=None) -> list[dict]:
    """Write the reproduction table as JSON (atomically) and return its rows."""
    from .files import write_json

    table = reproduction_rows(rows, directory)
    write_json(path, table)
    return table


def reproduction_blocks(rows: list[dict], table: list[dict]) -> list[tuple]:
    """Report blocks: the reproduction table and the take-off branches of every case."""
    return [
        (
            "table",
            "Reproduction: the paper's statements against this sweep's certified gaits ("
            + ", ".join(f"{sum(t['verdict'] == v for t in table)} {v}" for v in VERDICTS)
            + ")",
            ["claim", "paper", "ours", "verdict", "reason", "section"],
            [
                (t["claim"], t["paper"], t["ours"], t["verdict"], t["reason"], t["section"])
                for t in table
            ],
        ),
        (
            "table",
            "Take-off branches: every certified gait per case (preferred: lowest objective)",
            [
                "speed (m/s)",
                "r_VP (m)",
                "take-off",
                "leg length at TO (l0)",
                "duty factor",
                "objective",
                "",
            ],
            branch_table(branch_data(rows)),
        ),
    ]


def side_by_side(sweeps: dict) -> str:
    """A Markdown table of the reproduction rows of several sweeps ({label: directory}): claim,
    paper, section, then ours (verdict) per sweep; how the experiments' table of
    docs/guide/reproduction.md is made."""
    tables = {label: reproduction_rows(read_sweep_rows(d), d) for label, d in sweeps.items()}
    first = next(iter(tables.values()))
    lines = [
        "| claim | paper | section | " + " | ".join(tables) + " |",
        "|" + "---|" * (3 + len(tables)),
    ]
    for i, row in enumerate(first):
        cells = [row["claim"], row["paper"], row["section"]]
        cells += [f"{t[i]['ours']} ({t[i]['verdict']})" for t in tables.values()]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"
