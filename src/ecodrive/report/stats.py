"""Statistics of a sweep: means with Student-t confidence intervals, and fuel reductions paired by seed.

Everything here is computed from a sweep's ``runs.csv`` alone (:func:`compute_stats`), so ``stats.csv`` can be
rebuilt at any time, e.g. after a sweep was extended with more seeds.

Student-t quantiles are computed exactly (no scipy): the t distribution's CDF is the regularised incomplete beta
function, ``F(t) = 1 - I_x(df/2, 1/2) / 2`` with ``x = df / (df + t^2)`` for ``t > 0``, evaluated with its
continued fraction (modified Lentz, accurate to ~1e-14) and inverted by bisection. For 95 % two-sided
intervals this gives 12.7062 for 1 degree of freedom, 2.2281 for 10 and 1.9840 for 100.

Paired reductions. Runs with the same seed see identical background traffic, so the fuel reduction of a case
with respect to a reference case is computed seed by seed, ``100 * (fuel_ref - fuel_case) / fuel_ref`` [%], at
the same demand, erratic-share and offset-shift level, and its mean and confidence interval come from those
per-seed differences (a paired comparison, much tighter than comparing two means). This is the paper's Table 1
column "% Fuel Consumption Reduction wrt Case #3" and its "3.46 % less fuel" of case 2 against case 1.
"""

from __future__ import annotations

import functools
import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ecodrive.cases import DEFAULT_REFERENCE

if TYPE_CHECKING:  # pandas is imported where it is used: importing this module (and the CLI) stays light
    import pandas as pd

KEY_COLUMNS: tuple[str, ...] = ("case", "seed", "demand_veh_per_hour", "erratic_share", "offset_shift_s")
"""The columns of ``runs.csv`` that identify a run (a level left empty was not swept)."""
LEVEL_COLUMNS: tuple[str, ...] = KEY_COLUMNS[2:]
"""The swept levels other than the seed: arterial demand [veh/h], erratic share [-], signal-offset shift [s]."""
MEAN_QUANTITIES: tuple[str, ...] = ("fuel_g", "fuel_g_hbefa", "travel_time_s")
"""Metrics summarised per case and level by mean, standard deviation and confidence interval."""
COUNT_QUANTITIES: tuple[str, ...] = ("collisions", "red_light_violations", "stop_sign_violations")
"""Safety counts, summarised like the metrics and also totalled."""
REDUCTION_QUANTITIES: dict[str, str] = {
    "fuel_reduction_pct": "fuel_g",
    "fuel_hbefa_reduction_pct": "fuel_g_hbefa",
}
"""Paired reductions [%] and the metric each is computed from."""
EXTRA_PAIRS: tuple[tuple[str, str], ...] = (("v2i", "eco-cruise"), ("eco-cacc", "cacc"))
"""Further (case, reference) pairs: the paper's case 2 against case 1 (the benefit of V2I without traffic) and
case 5 against case 4 (the benefit of filtering the lead's acceleration, the paper's last comparison)."""
CONFIDENCE = 0.95
"""Two-sided confidence level of the intervals."""
STATS_COLUMNS: tuple[str, ...] = (
    "case",
    "reference",
    *LEVEL_COLUMNS,
    "quantity",
    "n",
    "n_failed",
    "mean",
    "std",
    "ci95_low",
    "ci95_high",
    "total",
)
"""The columns of ``stats.csv``: one row per case, level and quantity (``reference`` only for reductions)."""

_BETACF_EPS = 1e-15
_BETACF_TINY = 1e-300
_BETACF_MAX_ITER = 10_000


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c = 1.0
    d = 1.0 - qab * x / qap
    d = _BETACF_TINY if abs(d) < _BETACF_TINY else d
    d = 1.0 / d
    h = d
    for m in range(1, _BETACF_MAX_ITER + 1):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = _BETACF_TINY if abs(d) < _BETACF_TINY else d
        c = 1.0 + aa / c
        c = _BETACF_TINY if abs(c) < _BETACF_TINY else c
        d = 1.0 / d
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = _BETACF_TINY if abs(d) < _BETACF_TINY else d
        c = 1.0 + aa / c
        c = _BETACF_TINY if abs(c) < _BETACF_TINY else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _BETACF_EPS:
            break
    return h


def regularized_beta(a: float, b: float, x: float) -> float:
    """The regularised incomplete beta function ``I_x(a, b)`` for ``a, b > 0`` and ``0 <= x <= 1``."""
    if not (a > 0 and b > 0 and 0.0 <= x <= 1.0):
        raise ValueError(f"regularized_beta needs a, b > 0 and 0 <= x <= 1 (got {a}, {b}, {x})")
    if x in (0.0, 1.0):
        return x
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _betacf(a, b, x) / a
    return 1.0 - math.exp(log_front) * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """The CDF of Student's t distribution with ``df`` degrees of freedom."""
    if df <= 0:
        raise ValueError(f"degrees of freedom must be positive (got {df})")
    if math.isinf(t):
        return 1.0 if t > 0 else 0.0
    tail = 0.5 * regularized_beta(0.5 * df, 0.5, df / (df + t * t))
    return 1.0 - tail if t > 0 else tail


@functools.lru_cache(maxsize=1024)
def t_quantile(p: float, df: float) -> float:
    """The ``p`` quantile of Student's t distribution with ``df`` degrees of freedom (bisection on the CDF)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1) (got {p})")
    if p == 0.5:
        return 0.0
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < p:
        lo, hi = hi, 2.0 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, df) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-13 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class MeanCI:
    """Mean, sample standard deviation and Student-t confidence interval of a sample."""

    n: int
    """Number of finite values."""
    mean: float
    """Sample mean (NaN when ``n = 0``)."""
    std: float
    """Sample standard deviation, ``ddof = 1`` (NaN when ``n < 2``)."""
    low: float
    """Lower end of the confidence interval (NaN when ``n < 2``)."""
    high: float
    """Upper end of the confidence interval (NaN when ``n < 2``)."""


def mean_ci(values: Iterable[float], confidence: float = CONFIDENCE) -> MeanCI:
    """Mean and two-sided Student-t confidence interval ``mean +- t(1 - alpha/2, n - 1) * std / sqrt(n)``.

    Non-finite values (runs without that metric) are left out.
    """
    x = [float(v) for v in values]
    x = [v for v in x if math.isfinite(v)]
    n = len(x)
    if n == 0:
        return MeanCI(0, math.nan, math.nan, math.nan, math.nan)
    mean = statistics.fmean(x)
    if n < 2:
        return MeanCI(1, mean, math.nan, math.nan, math.nan)
    std = statistics.stdev(x)
    half = t_quantile(0.5 + 0.5 * confidence, n - 1) * std / math.sqrt(n)
    return MeanCI(n, mean, std, mean - half, mean + half)


def read_runs(runs_csv: str | Path) -> pd.DataFrame:
    """A sweep's ``runs.csv``: the last row of every key (a failed run redone later is superseded).

    A half-written last line (an interrupted sweep) is ignored.
    """
    import pandas as pd

    path = Path(runs_csv)
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    if not text.strip():
        return pd.DataFrame(columns=[*KEY_COLUMNS, "status", "error"])
    from io import StringIO

    df = pd.read_csv(StringIO(text), keep_default_na=True, on_bad_lines="skip")
    missing = [c for c in (*KEY_COLUMNS, "status") if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: not a sweep's runs.csv (missing columns {', '.join(missing)})")
    df["case"] = df["case"].astype(str)
    for col in LEVEL_COLUMNS:
        df[col] = pd.to_numeric(df[col], errors="coerce")
    return df.drop_duplicates(subset=list(KEY_COLUMNS), keep="last").reset_index(drop=True)


def ordered_cases(names: Iterable[str]) -> list[str]:
    """Case names without duplicates in the registry's order (human baseline, the paper's cases 1-5, the rest),
    unknown names last, alphabetically: tables and figures do not depend on the order runs finished in."""
    from ecodrive.cases import CASES

    registry = {name: i for i, name in enumerate(CASES)}
    unique = {str(n) for n in names}
    return sorted(unique, key=lambda n: (registry.get(n, len(registry)), n))


def _level_key(levels: Iterable[object]) -> tuple[float | None, ...]:
    """Level values as a hashable key (NaN, a level not swept, becomes ``None``)."""
    out: list[float | None] = []
    for v in levels:
        value = None if v is None else float(v)  # type: ignore[arg-type]
        out.append(None if value is None or math.isnan(value) else value)
    return tuple(out)


def swept_levels(runs: pd.DataFrame) -> list[str]:
    """The level columns actually swept in ``runs`` (not all empty)."""
    return [c for c in LEVEL_COLUMNS if c in runs.columns and runs[c].notna().any()]


def _pairs(
    cases: Sequence[str], reference: str | None, extra_pairs: Iterable[tuple[str, str]]
) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    if reference is not None and reference in cases:
        out += [(c, reference) for c in cases if c != reference]
    for case, ref in extra_pairs:
        if case in cases and ref in cases and (case, ref) not in out:
            out.append((case, ref))
    return out


def paired_reductions(
    runs: pd.DataFrame,
    reference: str | None = DEFAULT_REFERENCE,
    extra_pairs: Iterable[tuple[str, str]] = EXTRA_PAIRS,
) -> pd.DataFrame:
    """Per-seed reductions [%] of each case against the reference case, at each swept level.

    ``runs`` is :func:`read_runs`'s table (only ``status == "ok"`` rows are used). Returns a long table with
    the columns ``case, reference, <levels>, seed, quantity, value``.
    """
    import pandas as pd

    cols = ["case", "reference", *LEVEL_COLUMNS, "seed", "quantity", "value"]
    ok = runs[runs["status"] == "ok"] if "status" in runs.columns else runs
    if ok.empty:
        return pd.DataFrame(columns=cols)
    cases = ordered_cases(ok["case"])
    pairs = _pairs(cases, reference, list(extra_pairs))
    rows: list[dict[str, object]] = []
    group_cols = list(LEVEL_COLUMNS)
    for levels, grp in ok.groupby(group_cols, dropna=False, sort=True):
        level_values = dict(zip(group_cols, levels, strict=True))
        for quantity, metric in REDUCTION_QUANTITIES.items():
            if metric not in grp.columns:
                continue
            table = grp.pivot_table(index="seed", columns="case", values=metric, aggfunc="last", dropna=False)
            for case, ref in pairs:
                if case not in table.columns or ref not in table.columns:
                    continue
                f_case = pd.to_numeric(table[case], errors="coerce")
                f_ref = pd.to_numeric(table[ref], errors="coerce")
                valid = f_case.notna() & f_ref.notna() & (f_ref > 0)
                for seed in table.index[valid]:
                    value = 100.0 * (f_ref[seed] - f_case[seed]) / f_ref[seed]
                    rows.append(
                        {
                            "case": case,
                            "reference": ref,
                            **level_values,
                            "seed": int(seed),
                            "quantity": quantity,
                            "value": float(value),
                        }
                    )
    return pd.DataFrame(rows, columns=cols)


def _stat_row(
    case: str,
    reference: str,
    levels: dict[str, float],
    quantity: str,
    values: pd.Series,
    n_failed: int,
    with_total: bool,
) -> dict[str, object]:
    import pandas as pd

    ci = mean_ci(pd.to_numeric(values, errors="coerce"))
    total = float(pd.to_numeric(values, errors="coerce").sum()) if with_total else math.nan
    return {
        "case": case,
        "reference": reference,
        **levels,
        "quantity": quantity,
        "n": ci.n,
        "n_failed": n_failed,
        "mean": ci.mean,
        "std": ci.std,
        "ci95_low": ci.low,
        "ci95_high": ci.high,
        "total": total,
    }


def compute_stats(
    runs_csv: str | Path,
    reference: str | None = DEFAULT_REFERENCE,
    extra_pairs: Iterable[tuple[str, str]] = EXTRA_PAIRS,
) -> pd.DataFrame:
    """``stats.csv`` of a sweep, from its ``runs.csv`` alone (columns :data:`STATS_COLUMNS`).

    Per case and per swept level (demand, erratic share, offset shift; a column left empty was not swept):
    n, mean, standard deviation and 95 % Student-t interval of ``fuel_g``, ``fuel_g_hbefa`` and
    ``travel_time_s``; the same and the totals of collisions and red-light and STOP-sign violations; and the fuel
    reductions [%] paired by seed against ``reference`` (default the paper's case 3, ``acc``, when it was run)
    and for each of ``extra_pairs`` (default case 2 ``v2i`` against case 1 ``eco-cruise``). ``n`` counts the
    successful runs with a value, ``n_failed`` the case's failed runs at that level.
    """
    import pandas as pd

    runs = read_runs(runs_csv)
    if runs.empty:
        return pd.DataFrame(columns=list(STATS_COLUMNS))
    group_cols = list(LEVEL_COLUMNS)
    case_order = {c: i for i, c in enumerate(ordered_cases(runs["case"]))}
    rows: list[dict[str, object]] = []
    failed_by_group: dict[tuple[object, ...], int] = {}
    for (case, *levels), grp in runs.groupby(["case", *group_cols], dropna=False, sort=False):
        level_values = dict(zip(group_cols, levels, strict=True))
        ok = grp[grp["status"] == "ok"]
        n_failed = int((grp["status"] != "ok").sum())
        failed_by_group[(str(case), *_level_key(levels))] = n_failed
        for quantity in (*MEAN_QUANTITIES, *COUNT_QUANTITIES):
            if quantity not in grp.columns:
                continue
            values = ok[quantity]
            if quantity == "fuel_g_hbefa" and pd.to_numeric(values, errors="coerce").isna().all():
                continue  # the kinematic backend has no HBEFA fuel
            rows.append(
                _stat_row(
                    str(case), "", level_values, quantity, values, n_failed, quantity in COUNT_QUANTITIES
                )
            )
    reductions = paired_reductions(runs, reference, extra_pairs)
    for (case, ref, quantity, *levels), grp in reductions.groupby(
        ["case", "reference", "quantity", *group_cols], dropna=False, sort=False
    ):
        level_values = dict(zip(group_cols, levels, strict=True))
        n_failed = failed_by_group.get((str(case), *_level_key(levels)), 0)
        rows.append(
            _stat_row(str(case), str(ref), level_values, str(quantity), grp["value"], n_failed, False)
        )
    out = pd.DataFrame(rows, columns=list(STATS_COLUMNS))
    quantity_order = {
        q: i for i, q in enumerate((*MEAN_QUANTITIES, *COUNT_QUANTITIES, *REDUCTION_QUANTITIES))
    }
    out["_level_sort"] = list(zip(*(out[c].fillna(-math.inf) for c in group_cols), strict=True))
    out["_case_sort"] = out["case"].map(case_order)
    out["_ref_sort"] = out["reference"].map(lambda r: -1 if r == "" else case_order.get(r, len(case_order)))
    out["_q_sort"] = out["quantity"].map(quantity_order)
    out = out.sort_values(["_level_sort", "_ref_sort", "_case_sort", "_q_sort"], kind="stable")
    return out.drop(columns=["_level_sort", "_case_sort", "_ref_sort", "_q_sort"]).reset_index(drop=True)
