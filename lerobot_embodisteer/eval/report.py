"""Tables in the paper's layout from summary rows (task, robot, method, obstacles, n_episodes, tsr, rwd, cor).

- `main_table`: its Table 1, methods x tasks (TSR / RWD / COR) plus the average, averaged over arms, once per
  obstacle setting;
- `per_arm_table`: its Table 3 (full per-robot results), one block per task and obstacle setting;
- `ablation_table`: one row per swept value, averaged over arms and tasks;
- `check_targets`: the reproduction's targets (EmbodiSteer vs EE: TSR gain and relative COR reduction; the best
  TSR of the six methods; Joint vs EE without obstacles), measured on the rows.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from statistics import mean

from lerobot_embodisteer.steering.config import METHODS

__all__ = [
    "METHOD_COLORS",
    "METHOD_NAMES",
    "wilson_interval",
    "fisher_p",
    "difference_cell",
    "significance_table",
    "METHOD_ORDER",
    "average",
    "ordered",
    "main_table",
    "per_arm_table",
    "ablation_table",
    "safe_success_table",
    "check_targets",
    "targets_table",
]

METHOD_ORDER = METHODS
METHOD_NAMES = {
    "none": "Cartesian (floating)",
    "ee": "EE",
    "joint": "Joint",
    "ee_sampling": "EE w/ Sampling",
    "ee_cbf": "EE w/ CBF",
    "joint_cg": "Joint w/ CG",
    "embodisteer": "EmbodiSteer",
}


# One colour per method in every figure (matplotlib's tab10, in METHOD_ORDER).
METHOD_COLORS = {
    "none": "#7f7f7f",
    "ee": "#1f77b4",
    "joint": "#ff7f0e",
    "ee_sampling": "#9467bd",
    "ee_cbf": "#8c564b",
    "joint_cg": "#2ca02c",
    "embodisteer": "#d62728",
}


# The paper's Table 1 averages (9 arms, 3 tasks): TSR %, RWD, COR % with obstacles; TSR without.
PAPER_WITH_OBSTACLES = {
    "ee": (35.7, 0.614, 57.6),
    "ee_sampling": (38.4, 0.635, 54.8),
    "ee_cbf": (57.0, 0.722, 17.9),
    "joint_cg": (30.1, 0.505, 30.9),
    "embodisteer": (64.2, 0.777, 11.5),
}
PAPER_WITHOUT_OBSTACLES = {"ee": 90.0, "joint": 90.7}


def wilson_interval(percent: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """Binomial 95 % (Wilson score) interval, in %, of a rate of `percent` % over n episodes."""
    if n <= 0:
        return (0.0, 100.0)
    p = percent / 100.0
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / den
    return (100.0 * max(0.0, centre - half), 100.0 * min(1.0, centre + half))


def fisher_p(percent_a: float, n_a: int, percent_b: float, n_b: int) -> float:
    """Two-sided Fisher exact p of two rates (in %) over n_a and n_b episodes."""
    from scipy.stats import fisher_exact

    ka, kb = round(percent_a * n_a / 100.0), round(percent_b * n_b / 100.0)
    return float(fisher_exact([[ka, n_a - ka], [kb, n_b - kb]])[1])


def difference_cell(a: dict, base: dict, key: str, alpha: float | None = None) -> str:
    """`+d.d, p = P` for one averaged rate against a baseline's (`average` dicts); ` *` when p < alpha."""
    pv = fisher_p(a[key], a["n_episodes"], base[key], base["n_episodes"])
    star = " *" if alpha is not None and pv < alpha else ""
    return f"{a[key] - base[key]:+.1f}, p = {pv:.2g}{star}"


def _interval(percent: float, n: int) -> str:
    lo, hi = wilson_interval(percent, n)
    return f" [{lo:.0f}-{hi:.0f}]"


def ordered(values: Iterable[str], order: Sequence[str] = ()) -> list[str]:
    """Distinct values, those in `order` first (in that order), the rest as first seen."""
    seen = list(dict.fromkeys(values))
    return sorted(seen, key=lambda v: (order.index(v) if v in order else len(order), seen.index(v)))


def average(rows: Iterable[dict], **match: str) -> dict | None:
    """Mean tsr / rwd / cor (and summed n_episodes) of the rows whose fields equal `match`; None if none."""
    sel = [r for r in rows if all(r.get(k) == v for k, v in match.items())]
    if not sel:
        return None
    return {
        "n_episodes": sum(int(r["n_episodes"]) for r in sel),
        "n_rows": len(sel),
        **{k: mean(float(r[k]) for r in sel) for k in ("tsr", "rwd", "cor")},
        **({"ssr": mean(float(r["ssr"]) for r in sel)} if all("ssr" in r for r in sel) else {}),
    }


def _cells(avg: dict | None, with_cor: bool) -> list[str]:
    if avg is None:
        return ["", "", ""]
    return [f"{avg['tsr']:.1f}", f"{avg['rwd']:.3f}".lstrip("0"), f"{avg['cor']:.1f}" if with_cor else "--"]


def _bold_best(table: list[list[str]], cols: Sequence[int], lower_is_better: Sequence[bool]) -> None:
    for c, low in zip(cols, lower_is_better, strict=True):
        vals = [(float(r[c]), i) for i, r in enumerate(table) if r[c] not in ("", "--")]
        if len(vals) < 2:
            continue
        best = min(v for v, _ in vals) if low else max(v for v, _ in vals)
        for v, i in vals:
            if v == best:
                table[i][c] = f"**{table[i][c]}**"


def _markdown(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines)


def main_table(rows: Sequence[dict]) -> str:
    """Table 1: per obstacle setting and method, TSR / RWD / COR per task and their average over arms."""
    tasks = ordered(r["task"] for r in rows)
    header = ["Obstacles", "Method"]
    for t in [*tasks, "Average"]:
        header += [f"{t} TSR", f"{t} RWD", f"{t} COR"]
    header += ["Paper TSR", "Paper RWD", "Paper COR"]
    blocks = []
    for obst in ordered((r["obstacles"] for r in rows), ("none",)):
        with_cor = obst != "none"
        block, avgs = [], []
        for m in ordered((r["method"] for r in rows if r["obstacles"] == obst), METHOD_ORDER):
            line = ["w/o obs." if obst == "none" else f"w/ obs. ({obst})", METHOD_NAMES.get(m, m)]
            for t in tasks:
                line += _cells(average(rows, obstacles=obst, method=m, task=t), with_cor)
            avg = average(rows, obstacles=obst, method=m)
            line += _cells(avg, with_cor)
            block.append(line)
            avgs.append(avg)
        n = len(tasks) + 1
        _bold_best(
            block,
            [2 + 3 * i + j for i in range(n) for j in range(3 if with_cor else 2)],
            [j == 2 for _ in range(n) for j in range(3 if with_cor else 2)],
        )
        # The average over arms and tasks carries its binomial 95 % interval (pooled episodes).
        for line, avg in zip(block, avgs, strict=True):
            if avg is not None:
                line[-3] += _interval(avg["tsr"], avg["n_episodes"])
                if with_cor:
                    line[-1] += _interval(avg["cor"], avg["n_episodes"])
        for line, m in zip(
            block, ordered((r["method"] for r in rows if r["obstacles"] == obst), METHOD_ORDER), strict=True
        ):
            line += _paper_cells(m, with_cor)
        blocks += block
    return _markdown(header, blocks)


def _paper_cells(method: str, with_obstacles: bool) -> list[str]:
    """The paper's Table 1 average for a method (empty where it reports none)."""
    if with_obstacles:
        p = PAPER_WITH_OBSTACLES.get(method)
        return ["", "", ""] if p is None else [f"{p[0]:.1f}", f"{p[1]:.3f}".lstrip("0"), f"{p[2]:.1f}"]
    p = PAPER_WITHOUT_OBSTACLES.get(method)
    return ["", "", ""] if p is None else [f"{p:.1f}", "", "--"]


def per_arm_table(rows: Sequence[dict]) -> str:
    """Table 3: TSR / RWD / COR per arm, for each task, obstacle setting and method, with the arm average."""
    robots = ordered(r["robot"] for r in rows)
    out = []
    for task in ordered(r["task"] for r in rows):
        header = ["Obstacles", "Method", *robots, "Average"]
        body = []
        for obst in ordered((r["obstacles"] for r in rows if r["task"] == task), ("none",)):
            methods = [r["method"] for r in rows if r["task"] == task and r["obstacles"] == obst]
            for m in ordered(methods, METHOD_ORDER):
                line = ["w/o obs." if obst == "none" else obst, METHOD_NAMES.get(m, m)]
                for rb in [*robots, None]:
                    match = {"task": task, "obstacles": obst, "method": m, **({"robot": rb} if rb else {})}
                    a = average(rows, **match)
                    if a is None:
                        line.append("")
                    elif obst == "none":
                        line.append(f"{a['tsr']:.0f} / {a['rwd']:.2f}")
                    else:
                        line.append(f"{a['tsr']:.0f} / {a['rwd']:.2f} / {a['cor']:.0f}")
                body.append(line)
        out.append(f"**{task}** (cells: TSR % / RWD / COR %)\n\n" + _markdown(header, body))
    return "\n\n".join(out)


def safe_success_table(rows: Sequence[dict]) -> str:
    """Per obstacle setting and method, averaged over arms and tasks: TSR, COR and collision-free success."""
    body = []
    for obst in ordered((r["obstacles"] for r in rows), ("none",)):
        for m in ordered((r["method"] for r in rows if r["obstacles"] == obst), METHOD_ORDER):
            a = average(rows, obstacles=obst, method=m)
            ssr = f"{a['ssr']:.1f}" if "ssr" in a else ""
            body.append([obst, METHOD_NAMES.get(m, m), f"{a['tsr']:.1f}", f"{a['cor']:.1f}", ssr])
    return _markdown(["Obstacles", "Method", "TSR", "COR", "SSR (success without collision)"], body)


def significance_table(rows: Sequence[dict], baseline: str = "ee", alpha: float = 0.05) -> str:
    """Each method against `baseline` per obstacle setting (all arms and tasks pooled): TSR / COR with 95 %
    intervals, the difference and its two-sided Fisher exact p; `*` marks p < alpha."""
    body = []
    for obst in ordered((r["obstacles"] for r in rows), ("none",)):
        base = average(rows, obstacles=obst, method=baseline)
        if base is None:
            continue
        for m in ordered((r["method"] for r in rows if r["obstacles"] == obst), METHOD_ORDER):
            a = average(rows, obstacles=obst, method=m)
            cells = [obst, METHOD_NAMES.get(m, m), str(a["n_episodes"])]
            for k in ("tsr", "cor"):
                cells.append(f"{a[k]:.1f}{_interval(a[k], a['n_episodes'])}")
                if m == baseline:
                    cells.append("(baseline)")
                    continue
                cells.append(difference_cell(a, base, k, alpha))
            body.append(cells)
    name = METHOD_NAMES.get(baseline, baseline)
    return _markdown(
        [
            "Obstacles",
            "Method",
            "episodes",
            "TSR [95 % CI]",
            f"TSR vs {name}",
            "COR [95 % CI]",
            f"COR vs {name}",
        ],
        body,
    )


def ablation_table(rows: Sequence[dict]) -> str:
    """One line per (ablation, value): TSR / RWD / COR averaged over the arms and tasks it ran on."""
    body = []
    for name in ordered(r["ablation"] for r in rows):
        sub = [r for r in rows if r["ablation"] == name]
        for value in ordered(r["value"] for r in sub):
            a = average(sub, value=value)
            method = sub[0]["method"]
            ssr = f"{a['ssr']:.1f}" if "ssr" in a else ""
            n = a["n_episodes"]
            body.append(
                [
                    name,
                    value,
                    METHOD_NAMES.get(method, method),
                    f"{a['tsr']:.1f}{_interval(a['tsr'], n)}",
                    f"{a['rwd']:.3f}",
                    f"{a['cor']:.1f}{_interval(a['cor'], n)}",
                    ssr,
                    str(n),
                ]
            )
    return _markdown(
        ["Ablation", "Value", "Method", "TSR [95 % CI]", "RWD", "COR [95 % CI]", "SSR", "episodes"], body
    )


def _target(target: str, goal: str, measured: float | str, ok: bool) -> dict:
    """One acceptance check as results.json stores it."""
    return {"target": target, "goal": goal, "measured": measured, "ok": ok}


def check_targets(rows: Sequence[dict]) -> list[dict]:
    """The acceptance targets of the reproduction, measured on rows with and without obstacles."""
    obstacle_settings = [o for o in ordered(r["obstacles"] for r in rows) if o != "none"]
    obs_rows = [r for r in rows if r["obstacles"] in obstacle_settings]
    out: list[dict] = []
    ee, es = average(obs_rows, method="ee"), average(obs_rows, method="embodisteer")
    if ee and es:
        rel = 100.0 * (ee["cor"] - es["cor"]) / ee["cor"] if ee["cor"] > 0 else float("nan")
        gain = es["tsr"] - ee["tsr"]
        out += [
            _target("COR reduction of embodisteer vs ee, relative (%)", ">= 60", round(rel, 1), rel >= 60.0),
            _target("TSR gain of embodisteer over ee (points)", ">= 20", round(gain, 1), gain >= 20.0),
            _target("paper: TSR gain of embodisteer over ee (points)", ">= 28.5", round(gain, 1), gain >= 28.5),
            _target("paper: embodisteer TSR, averaged over arms and tasks (%)", ">= 70", round(es["tsr"], 1),
                    es["tsr"] >= 70.0),
            _target("paper: embodisteer COR, averaged over arms and tasks (%)", "<= 10", round(es["cor"], 1),
                    es["cor"] <= 10.0),
        ]  # fmt: skip
    per_method = {m: average(obs_rows, method=m) for m in ordered(r["method"] for r in obs_rows)}
    if es and len(per_method) > 1:
        best = max(per_method, key=lambda m: per_method[m]["tsr"])
        measured = f"{best} ({per_method[best]['tsr']:.1f})"
        ok = per_method[best]["tsr"] <= es["tsr"]
        out.append(
            _target("embodisteer has the best average TSR with obstacles", "embodisteer", measured, ok)
        )
    if ee and es:
        robots = ordered(r["robot"] for r in obs_rows)
        per_arm = {
            rb: (average(obs_rows, method="embodisteer", robot=rb), average(obs_rows, method="ee", robot=rb))
            for rb in robots
        }
        worse = [rb for rb, (a, b) in per_arm.items() if a and b and a["tsr"] < b["tsr"]]
        measured = "all arms" if not worse else "below on " + ", ".join(worse)
        out.append(_target("embodisteer TSR >= ee on every arm", "all arms", measured, not worse))
    ee0, j0 = average(rows, method="ee", obstacles="none"), average(rows, method="joint", obstacles="none")
    if ee0 and j0:
        gap = j0["tsr"] - ee0["tsr"]
        out.append(
            _target("without obstacles, joint TSR within 3 points of ee", ">= -3", round(gap, 1), gap >= -3.0)
        )
    return out


def targets_table(checks: Sequence[dict]) -> str:
    """The target checks as a Markdown table."""
    return _markdown(
        ["Target", "Goal", "Measured", "Met"],
        [[c["target"], str(c["goal"]), str(c["measured"]), "yes" if c["ok"] else "**no**"] for c in checks],
    )
