"""Two campaigns of the same cells and seeds: what changed beyond the noise.

Runs are matched by (cell, seed), so the two sides saw the same robot, wind and noise draws; each
cell is tested paired: success by the exact McNemar test, touchdown error and time to land (seeds
where both landed) by a bootstrap of the mean difference.  Every test of the comparison is one
family, corrected by Holm's procedure, and only what survives at ``alpha`` is flagged.  A flagged
worsening — fewer landings, larger error, longer time — is a regression, and makes `lander
campaign compare` exit non-zero, so it can gate a change.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lander.campaign.stats import PairedInterval, holm, mcnemar_exact, paired_bootstrap
from lander.campaign.store import read_campaign, read_runs


@dataclass
class Test:
    cell: str
    label: str
    metric: str  # success | touchdown_error_m | time_to_land_s
    base: float
    new: float
    p_value: float
    worse: bool  # the direction of the change, whether or not it is significant
    detail: str
    significant: bool = False


@dataclass
class Comparison:
    tests: list[Test]
    matched_runs: int
    unmatched_runs: int
    alpha: float

    @property
    def regressions(self) -> list[Test]:
        return [t for t in self.tests if t.significant and t.worse]

    @property
    def improvements(self) -> list[Test]:
        return [t for t in self.tests if t.significant and not t.worse]


def _index(directory: Path) -> dict[tuple[str, int], dict[str, Any]]:
    return {(r["cell"], int(r["seed"])): r for r in read_runs(directory) if r.get("outcome") != "error"}


def compare(base_dir: Path, new_dir: Path, alpha: float = 0.05) -> Comparison:
    base, new = _index(base_dir), _index(new_dir)
    labels = {c["id"]: c["label"] for c in read_campaign(new_dir)["cells"]}
    labels |= {c["id"]: c["label"] for c in read_campaign(base_dir)["cells"] if c["id"] not in labels}
    keys = sorted(set(base) & set(new))
    unmatched = len(set(base) ^ set(new))
    by_cell: dict[str, list[tuple[dict[str, Any], dict[str, Any]]]] = {}
    for key in keys:
        by_cell.setdefault(key[0], []).append((base[key], new[key]))
    tests: list[Test] = []
    for cell, pairs in by_cell.items():
        label = labels.get(cell, cell)
        b_landed = [p[0]["outcome"] == "landed" for p in pairs]
        n_landed = [p[1]["outcome"] == "landed" for p in pairs]
        only_base = sum(b and not n for b, n in zip(b_landed, n_landed, strict=True))
        only_new = sum(n and not b for b, n in zip(b_landed, n_landed, strict=True))
        rate_b, rate_n = sum(b_landed) / len(pairs), sum(n_landed) / len(pairs)
        tests.append(
            Test(
                cell,
                label,
                "success",
                rate_b,
                rate_n,
                mcnemar_exact(only_base, only_new),
                rate_n < rate_b,
                f"{sum(b_landed)}/{len(pairs)} → {sum(n_landed)}/{len(pairs)} "
                f"(landed only before {only_base}, only now {only_new})",
            )
        )
        both = [p for p in pairs if p[0]["outcome"] == "landed" and p[1]["outcome"] == "landed"]
        for metric, unit in (("touchdown_error_m", "m"), ("time_to_land_s", "s")):
            values = [
                (p[0][metric], p[1][metric])
                for p in both
                if p[0][metric] is not None and p[1][metric] is not None
            ]
            interval = paired_bootstrap([v[0] for v in values], [v[1] for v in values])
            if interval is None:
                continue
            tests.append(_metric_test(cell, label, metric, unit, values, interval))
    flags = holm([t.p_value for t in tests], alpha)
    for t, flag in zip(tests, flags, strict=True):
        t.significant = flag
    return Comparison(tests, len(keys), unmatched, alpha)


def _metric_test(
    cell: str, label: str, metric: str, unit: str, values: list[tuple[float, float]], ci: PairedInterval
) -> Test:
    mean_b = sum(v[0] for v in values) / len(values)
    mean_n = sum(v[1] for v in values) / len(values)
    digits = 3 if unit == "m" else 2
    return Test(
        cell,
        label,
        metric,
        mean_b,
        mean_n,
        ci.p_value,
        ci.mean_diff > 0.0,
        f"mean {mean_b:.{digits}f} → {mean_n:.{digits}f} {unit}, Δ {ci.mean_diff:+.{digits}f} "
        f"(95 % CI {ci.low:+.{digits}f} … {ci.high:+.{digits}f}) over {ci.n} seeds landed in both",
    )


def render(c: Comparison) -> list[str]:
    lines = [
        f"{c.matched_runs} runs matched by (cell, seed), {c.unmatched_runs} unmatched; "
        f"{len(c.tests)} paired tests, Holm-corrected at family-wise α = {c.alpha}",
    ]
    if not c.regressions and not c.improvements:
        lines.append("no significant change")
    for title, tests in (("REGRESSION", c.regressions), ("improvement", c.improvements)):
        for t in tests:
            lines.append(f"{title}: {t.label}: {t.metric}: {t.detail}; p = {t.p_value:.2g}")
    return lines


def as_json(c: Comparison) -> dict[str, Any]:
    return {
        "matched_runs": c.matched_runs,
        "unmatched_runs": c.unmatched_runs,
        "alpha": c.alpha,
        "regressions": len(c.regressions),
        "improvements": len(c.improvements),
        "tests": [t.__dict__ for t in c.tests],
    }
