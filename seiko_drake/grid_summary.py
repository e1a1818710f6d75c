"""The grid's summaries: success per cell, the paired comparison of the variants
(exact McNemar test), ``success.csv``, ``success.md`` and ``heatmap.png``."""
import csv
import math
import typing
from pathlib import Path

import numpy as np

from seiko_drake.grid_config import GridConfig
from seiko_drake.grid_trials import read_trials_csv, row_key

__all__ = ["summarize", "mcnemar_exact_p", "paired_comparison", "overall",
           "write_summaries", "success_markdown", "write_heatmap", "grid_title"]


def summarize(rows: typing.Iterable[dict], cfg: GridConfig | None = None) -> dict:
    """{variant: {(velocity, mass): (successes, trials)}} over the rows (one per key)."""
    seen = _latest_by_key(rows)
    table: dict = {}
    if cfg is not None:  # every cell of the grid, also those without a trial yet
        for variant in cfg.variants:
            for v in cfg.velocities_cm_s:
                for m in cfg.masses_kg:
                    table.setdefault(variant, {})[(round(float(v), 6),
                                                   round(float(m), 6))] = [0, 0]
    for (variant, v, m, _), r in seen.items():
        cell = table.setdefault(variant, {}).setdefault((v, m), [0, 0])
        cell[0] += _flag(r["success"])
        cell[1] += 1
    return {variant: {k: tuple(c) for k, c in cells.items()}
            for variant, cells in table.items()}


def _flag(value) -> bool:
    """A trials.csv 0/1 column (``success``, ``fell``) as a bool."""
    return bool(int(float(value)))


def _latest_by_key(rows: typing.Iterable[dict]) -> dict:
    """{trial key: row}, the last row of a key winning (as :func:`summarize` counts)."""
    return {row_key(r): r for r in rows}


def mcnemar_exact_p(a_only: int, b_only: int) -> float:
    """Two-sided exact McNemar (sign) test on the discordant pairs of a paired design.

    Under "a and b are equally robust" each discordant pair goes either way with
    probability 1/2, so the count one way is Binomial(a_only + b_only, 1/2).
    """
    if a_only < 0 or b_only < 0:
        raise ValueError(f"discordant counts must be >= 0, got {a_only}, {b_only}")
    n = a_only + b_only
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, j) for j in range(min(a_only, b_only) + 1))
    return min(1.0, 2.0 * tail / 2.0 ** n)


def paired_comparison(rows: typing.Iterable[dict], a: str, b: str) -> dict:
    """Variant ``a`` against ``b`` on the trials both ran (same speed, mass and trial
    index, hence the same target: the grid's common random numbers).

    Returns ``pairs`` (how many such trials), ``both`` / ``neither`` (both stood, both
    fell), ``a_only`` / ``b_only`` (the keys ``(velocity, mass, trial)`` where only that
    variant stood), ``p_value``, the exact McNemar test on the discordant pairs, and
    ``fall_delay_s``: for the pairs where both fell (at a recorded time), a's fall time
    minus b's (> 0: a fell later).
    """
    latest = _latest_by_key(rows)
    ok = {k: _flag(r["success"]) for k, r in latest.items()}

    def fell_at(key):
        r = latest[key]
        t = str(r.get("fell_at_s", "")).strip()
        return float(t) if _flag(r.get("fell") or 0) and t else None
    fall_delay_s = []
    a_only, b_only, both, neither, pairs = [], [], 0, 0, 0
    for (variant, v, m, i), sa in sorted(ok.items()):
        if variant != a or (b, v, m, i) not in ok:
            continue
        sb = ok[(b, v, m, i)]
        pairs += 1
        if sa and sb:
            both += 1
        elif sa:
            a_only.append((v, m, i))
        elif sb:
            b_only.append((v, m, i))
        else:
            neither += 1
        ta, tb = fell_at((variant, v, m, i)), fell_at((b, v, m, i))
        if ta is not None and tb is not None:
            fall_delay_s.append(ta - tb)
    return {"a": a, "b": b, "pairs": pairs, "both": both, "neither": neither,
            "a_only": a_only, "b_only": b_only,
            "p_value": mcnemar_exact_p(len(a_only), len(b_only)),
            "fall_delay_s": fall_delay_s}


def _axes(cells: dict) -> tuple[list, list]:
    return sorted({k[0] for k in cells}), sorted({k[1] for k in cells})


def overall(cells: dict) -> tuple[int, int]:
    return sum(s for s, _ in cells.values()), sum(n for _, n in cells.values())


def write_summaries(out: str | Path, cfg: GridConfig | None = None) -> dict:
    """success.csv, success.md and heatmap.png from out/trials.csv."""
    out = Path(out)
    rows = read_trials_csv(out / "trials.csv")
    summary = summarize(rows, cfg)
    with (out / "success.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variant", "velocity_cm_s", "mass_kg", "successes", "trials",
                    "success_ratio"])
        for variant, cells in summary.items():
            for (v, m), (s, n) in sorted(cells.items()):
                w.writerow([variant, f"{v:g}", f"{m:g}", s, n,
                            f"{s / n:.3f}" if n else ""])
    variants = list(summary)
    pairs = [paired_comparison(rows, a, b) for i, a in enumerate(variants)
             for b in variants[:i]]
    title = grid_title(cfg)
    (out / "success.md").write_text(success_markdown(summary, pairs, title=title))
    write_heatmap(summary, out / "heatmap.png", title=title)
    return summary


GRID_TITLE = "Robustness grid (paper Fig. 7)"


def grid_title(cfg: GridConfig | None = None) -> str:
    """The summaries' title; it names the station's engine when it is not Drake's."""
    engine = cfg.engine if cfg is not None else "drake"
    if engine == "drake":
        return GRID_TITLE
    return f"{GRID_TITLE} on the {_ENGINE_NAMES.get(engine, engine)} station"


_ENGINE_NAMES = {"mujoco": "MuJoCo"}


def success_markdown(summary: dict, pairs: typing.Sequence[dict] = (), *,
                     title: str = GRID_TITLE) -> str:
    lines = [f"# {title}", "",
             "Success = no fall (base drop > 0.25 m or tilt > 45 deg, `FallCriteria`), "
             "the sequence completed and, if the protocol sets `standing_drop_m`, the base "
             "within it of its initial height at the end. Cells: successes/trials.", ""]
    for variant, cells in summary.items():
        vs, ms = _axes(cells)
        s, n = overall(cells)
        ratio = f"{100.0 * s / n:.0f}%" if n else "n/a"
        lines += [f"## {variant}: {s}/{n} = {ratio}", "",
                  "| mass kg \\ speed cm/s | " + " | ".join(f"{v:g}" for v in vs) + " |",
                  "|---" * (len(vs) + 1) + "|"]
        for m in reversed(ms):
            row = []
            for v in vs:
                cs, cn = cells.get((v, m), (0, 0))
                row.append(f"{cs}/{cn}" if cn else "-")
            lines.append(f"| {m:g} | " + " | ".join(row) + " |")
        lines.append("")
    if pairs:
        lines += ["## Paired comparison", "",
                  "Each trial index has the same target in every cell, so two variants "
                  "are compared trial by trial. Discordant pairs: trials where only one "
                  "of the two stood. p: two-sided exact McNemar test on those (the "
                  "chance of a split at least this uneven if the two were equally "
                  "robust). When both fell: in how many pairs a fell later / earlier "
                  "than b, and the median of a's fall time minus b's.", "",
                  "| a vs b | pairs | both stood | both fell | only a stood | "
                  "only b stood | p | both fell: a later / earlier, median |",
                  "|---|---|---|---|---|---|---|---|"]
        for c in pairs:
            dt = c["fall_delay_s"]
            delay = (f"{sum(x > 0 for x in dt)} / {sum(x < 0 for x in dt)}, "
                     f"{float(np.median(dt)):+.2f} s" if dt else "-")
            lines.append(f"| {c['a']} vs {c['b']} | {c['pairs']} | {c['both']} | "
                         f"{c['neither']} | {len(c['a_only'])} | {len(c['b_only'])} | "
                         f"{c['p_value']:.2g} | {delay} |")
        lines.append("")
        for c in pairs:
            for who, keys in ((c["a"], c["a_only"]), (c["b"], c["b_only"])):
                if keys and len(keys) <= 12:
                    where = ", ".join(f"{v:g} cm/s {m:g} kg #{i}" for v, m, i in keys)
                    other = c["b"] if who == c["a"] else c["a"]
                    lines.append(f"- only {who} stood (vs {other}): {where}")
        lines.append("")
    return "\n".join(lines)


def write_heatmap(summary: dict, path: str | Path, *,
                  title: str = GRID_TITLE) -> None:
    """One panel per variant: success ratio over speed (x) and mass (y), like Fig. 7."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    variants = list(summary) or ["(no trials)"]
    fig, axes = plt.subplots(1, len(variants), figsize=(4.0 * len(variants) + 1.5, 4.0),
                             squeeze=False)
    im = None
    for ax, variant in zip(axes[0], variants):
        cells = summary.get(variant, {})
        vs, ms = _axes(cells)
        grid = np.full((len(ms), len(vs)), np.nan)
        for (v, m), (s, n) in cells.items():
            if n:
                grid[ms.index(m), vs.index(v)] = s / n
        im = ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0,
                       aspect="auto")
        for (v, m), (s, n) in cells.items():
            # Black on the light middle of the colour map, white on its dark ends.
            color = _text_color(im.cmap(im.norm(s / n))) if n else "black"
            ax.text(vs.index(v), ms.index(m), f"{s}/{n}" if n else "-", ha="center",
                    va="center", fontsize=8, color=color)
        s, n = overall(cells)
        ax.set_title(f"{variant}: {100.0 * s / n:.0f}% success" if n else variant)
        ax.set_xticks(range(len(vs)), [f"{v:g}" for v in vs])
        ax.set_yticks(range(len(ms)), [f"{m:g}" for m in ms])
        ax.set_xlabel("left-hand speed [cm/s]")
        if ax is axes[0][0]:
            ax.set_ylabel("added left-hand mass [kg]")
    if im is not None:
        fig.colorbar(im, ax=list(axes[0]), label="success ratio", shrink=0.9)
    fig.suptitle(f"{title}: successes / trials per cell")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _text_color(rgba) -> str:
    """Black or white, whichever reads better on ``rgba`` (by its relative luminance)."""
    def linear(c: float) -> float:
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
    r, g, b = (linear(float(c)) for c in rgba[:3])
    return "black" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.179 else "white"
