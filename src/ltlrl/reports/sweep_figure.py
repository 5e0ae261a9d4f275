"""The summary figure of a sweep (``ltlrl sweep``: ``OUT/summary.png``).

Three panels over the sweep's records (:mod:`ltlrl.sweep`), one colour per recipe (and
automaton, when a sweep varies it): the exact probability of each learned policy against
the task's Pmax (on the diagonal: optimal); the success rate (p >= 0.99 · Pmax) with the
count of failed cells; the distribution of simulator steps per run (log scale).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ltlrl.atomic import atomic_write  # noqa: E402

#: One marker per group of the scatter panel.
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "*")
#: Horizontal spread of the groups' points at one Pmax (in probability units).
DODGE = 0.03


def dodge(i: int, n: int) -> float:
    """The horizontal offset of group ``i`` of ``n``: the groups side by side, centred
    on the true Pmax, within :data:`DODGE`."""
    return 0.0 if n < 2 else DODGE * (i / (n - 1) - 0.5)


def _group(r: dict) -> str:
    aut = r.get("automaton") or "e-ldgba"
    return r["recipe"] if aut == "e-ldgba" else f"{r['recipe']} ({aut})"


def summary_figure(records: Sequence[dict], path: str | os.PathLike[str]) -> Path:
    """Draw the summary of ``records`` and write it (PNG) to ``path`` atomically."""
    groups = list(dict.fromkeys(_group(r) for r in records))
    colors = {g: plt.cm.tab10(i % 10) for i, g in enumerate(groups)}
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    ax = axes[0]
    for i, g in enumerate(groups):
        ok = [r for r in records if _group(r) == g and r.get("status") == "ok"]
        ax.scatter(  # dodged and hollow, a marker each: no recipe hides another's points
            [r["pmax"] + dodge(i, len(groups)) for r in ok],
            [r["policy_probability"] for r in ok],
            s=22,
            alpha=0.75,
            facecolors="none",
            edgecolors=[colors[g]],
            linewidths=1.1,
            marker=MARKERS[i % len(MARKERS)],
            label=g,
        )
    ax.plot([0, 1], [0, 1], color="grey", lw=0.8, ls="--")
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("Pmax of the task (exact; recipes side by side)")
    ax.set_ylabel("probability of the learned policy (exact)")
    ax.set_title("learned policy against Pmax")
    if groups:
        ax.legend(fontsize=8, loc="upper left")
    ax = axes[1]
    rates, labels = [], []
    for i, g in enumerate(groups):
        mine = [r for r in records if _group(r) == g]
        failed = sum(r.get("status") != "ok" for r in mine)
        rate = sum(bool(r.get("success")) for r in mine) / len(mine)
        rates.append(rate)
        labels.append(g)
        ax.text(
            i,
            rate + 0.02,
            f"{rate:.0%}" + (f"\n{failed} failed" if failed else ""),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    ax.bar(range(len(groups)), rates, color=[colors[g] for g in groups])
    ax.set_xticks(range(len(groups)), labels, rotation=20, ha="right", fontsize=8)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("share of cells with p >= 0.99 Pmax")
    ax.set_title(f"success rate ({len(records)} cells)")
    ax = axes[2]
    steps = [
        [
            r["steps"]
            for r in records
            if _group(r) == g and r.get("status") == "ok" and r.get("steps")
        ]
        for g in groups
    ]
    shown = [i for i, s in enumerate(steps) if s]
    if shown:
        box = ax.boxplot(
            [steps[i] for i in shown], positions=range(len(shown)), patch_artist=True, widths=0.6
        )
        for patch, i in zip(box["boxes"], shown):
            patch.set_facecolor(colors[groups[i]])
            patch.set_alpha(0.6)
        ax.set_yscale("log")
        ax.set_xticks(
            range(len(shown)), [groups[i] for i in shown], rotation=20, ha="right", fontsize=8
        )
    ax.set_ylabel("simulator steps per run")
    ax.set_title("learning effort")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    data = buf.getvalue()
    return atomic_write(path, lambda fh: fh.write(data))
