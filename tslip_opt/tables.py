"""Plain-text tables of a solution's analysis (``tslip-opt show``, the reports' text block)."""
from __future__ import annotations

WORK_ROWS = ("spring", "damper", "leg", "hip")
ENERGY_ROWS = (
    "kinetic_x",
    "kinetic_y",
    "kinetic_linear",
    "kinetic_angular",
    "potential",
    "total_com",
    "spring",
)


def solver_outcome(solver: dict) -> str:
    """What solved the NLP and how it ended, from a ``solution.json`` "solver" record."""
    if solver.get("method") == "newton":
        return "Newton's method (square system from a solved neighbour), converged"
    return f"IPOPT {solver['ipopt_status']}"


def _table(title: str, header: list[str], rows: list[list]) -> str:
    """A titled plain-text table, columns padded to their widest cell (numbers right-aligned)."""
    cells = [header] + [[_fmt(c) for c in row] for row in rows]
    widths = [max(len(str(r[i])) for r in cells) for i in range(len(header))]
    lines = [title, "  ".join(str(h).ljust(w) for h, w in zip(header, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += [
        "  ".join(
            str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(row, widths))
        )
        for row in cells[1:]
    ]
    return "\n".join(lines)


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.3e}"
    return str(value)


def solution_tables(data: dict) -> str:
    """Work, energy, cost of transport and metrics tables of a solution.json dict."""
    parts = []
    work = data.get("work") or {}
    if work:
        parts.append(
            _table(
                "Work per step (J, on the body)",
                ["element", "positive", "negative", "net"],
                [[k, work[k]["positive"], work[k]["negative"], work[k]["net"]] for k in WORK_ROWS],
            )
        )
        parts.append(
            _table(
                "Energy balance (J)",
                ["quantity", "value"],
                [
                    ["spring energy lost at take-off", work["spring_energy_lost_at_takeoff"]],
                    ["hip + damper + spring net (residual)", work["balance_residual"]],
                ],
            )
        )
    energy = data.get("energy") or {}
    if energy:
        parts.append(
            _table(
                "CoM energies over the step (J)",
                ["energy", "min", "max", "mean", "fluctuation"],
                [
                    [k] + [energy[k][c] for c in ("min", "max", "mean", "fluctuation")]
                    for k in ENERGY_ROWS
                ],
            )
        )
    cot = data.get("cost_of_transport") or {}
    if cot:
        parts.append(_table("Hip cost of transport (hip work per step / (m g step length), -)",
                            ["kind", "value"], [[k, v] for k, v in cot.items()]))
    metrics = data.get("metrics") or {}
    if metrics:
        parts.append(
            _table("Gait metrics", ["metric", "value"], [[k, v] for k, v in metrics.items()])
        )
    return "\n\n".join(parts)
