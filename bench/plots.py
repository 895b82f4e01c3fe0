"""The harness's charts and table, from the rows of rd.csv (see rd.py): KG and STED against
bpvf per animation, a speed chart, and the Pareto table (lowest bpvf reaching a quality target).
"""
import collections

import numpy as np

MARKERS = "os^vDP*Xh<>"


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def front(points):
    """The lower-left Pareto front of (rate, error) points, sorted by rate: each point kept
    has a lower error than every point of lower or equal rate."""
    best, out = np.inf, []
    for x, y in sorted(points):
        if y < best:
            out.append((x, y))
            best = y
    return out


def rd_charts(rows, out, labels, order, kg_target, sted_target):
    """One PNG per animation, rd_<animation>.png: KG (left) and STED (right) against bpvf, log
    axes, every run a faint marker, each method's Pareto front a line; targets dashed."""
    plt = _plt()
    by_anim = collections.defaultdict(list)
    for r in rows:
        by_anim[r["animation"]].append(r)
    paths = []
    for anim, rs in sorted(by_anim.items()):
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
        for ax, metric, target, title in ((axes[0], "kg", kg_target, "KG error (%)"),
                                          (axes[1], "sted", sted_target, "STED")):
            for i, m in enumerate(order):
                pts = [(r["bpvf"], r[metric]) for r in rs if r["method"] == m and r[metric] > 0]
                if not pts:
                    continue
                color = "C%d" % i
                xs, ys = zip(*pts)
                ax.scatter(xs, ys, s=12, color=color, alpha=0.35, marker=MARKERS[i % len(MARKERS)])
                fx, fy = zip(*front(pts))
                ax.plot(fx, fy, "-", color=color, marker=MARKERS[i % len(MARKERS)], ms=5, label=labels.get(m, m))
            ax.axhline(target, color="k", ls="--", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("bpvf (whole stream, bits per vertex per frame)")
            ax.set_ylabel(title)
            ax.grid(True, which="both", alpha=0.25)
        n, t = rs[0]["n"], rs[0]["t"]
        axes[0].set_title("%s (%d vertices, %d frames): KG vs rate" % (anim, n, t))
        axes[1].set_title("STED vs rate (dashed: the Pareto table's target)")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        p = out / ("rd_%s.png" % anim)
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def speed_chart(rows, path, labels, order):
    """speed.png: median encode and decode seconds per frame of each method on each animation."""
    plt = _plt()
    anims = sorted({r["animation"] for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    width = 0.8 / max(len(order), 1)
    for ax, col, title in ((axes[0], "enc_s_per_frame", "encode"), (axes[1], "dec_s_per_frame", "decode")):
        for i, m in enumerate(order):
            vals = []
            for a in anims:
                v = [r[col] for r in rows if r["method"] == m and r["animation"] == a]
                vals.append(float(np.median(v)) if v else np.nan)
            ax.bar(np.arange(len(anims)) + (i - (len(order) - 1) / 2) * width, vals, width,
                   color="C%d" % i, label=labels.get(m, m))
        ax.set_yscale("log")
        ax.set_xticks(np.arange(len(anims)))
        ax.set_xticklabels(anims, rotation=15)
        ax.set_ylabel("seconds per frame (median over the sweep)")
        ax.set_title("%s time per frame (2-core CPU)" % title)
        ax.grid(True, axis="y", which="both", alpha=0.25)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def pareto_table(rows, order, anims, kg_target, sted_target):
    """Markdown: per method and animation, the lowest bpvf of a run with KG <= kg_target and
    STED <= sted_target (its parameters beneath), or 'not reached' (with the run count)."""
    anims = [a for a in anims if any(r["animation"] == a for r in rows)]
    lines = ["Lowest bpvf reaching KG <= %g %% and STED <= %g (parameters of that run; "
             "'not reached' if no run of the sweep did)." % (kg_target, sted_target), "",
             "| method | " + " | ".join(anims) + " |", "|---" * (len(anims) + 1) + "|"]
    for m in order:
        cells = []
        for a in anims:
            rs = [r for r in rows if r["method"] == m and r["animation"] == a]
            ok = [r for r in rs if r["kg"] <= kg_target and r["sted"] <= sted_target]
            if not rs:
                cells.append("-")
            elif ok:
                b = min(ok, key=lambda r: r["bpvf"])
                cells.append("%.3f (%s)" % (b["bpvf"], b["params"]))
            else:
                cells.append("not reached (%d runs; best KG %.3g, STED %.3g)"
                             % (len(rs), min(r["kg"] for r in rs), min(r["sted"] for r in rs)))
        if any(c != "-" for c in cells):
            lines.append("| %s | " % m + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: The quality ladder of ladder_table: (KG percent, STED) limits, strictest first.
LEVELS = ((0.5, 0.01), (0.5, 0.02), (1.0, 0.03), (2.0, 0.05), (5.0, 0.1))


def ladder_table(rows, anims, ours, levels=LEVELS):
    """Markdown: per quality level (KG <= k and STED <= s) and animation, `ours`'s lowest bpvf
    there against the best other method's (name), and their ratio (< 1: ours is cheaper)."""
    anims = [a for a in anims if any(r["animation"] == a for r in rows)]
    lines = ["Lowest bpvf per quality level: %s against the best other method (ratio < 1: %s is cheaper)." % (ours, ours),
             "", "| KG <= %, STED <= | " + " | ".join(anims) + " |", "|---" * (len(anims) + 1) + "|"]
    for kg, st in levels:
        cells = []
        for a in anims:
            ok = [r for r in rows if r["animation"] == a and r["kg"] <= kg and r["sted"] <= st]
            mine = [r["bpvf"] for r in ok if r["method"] == ours]
            other = [r for r in ok if r["method"] != ours]
            best = min(other, key=lambda r: r["bpvf"]) if other else None
            if not mine and not best:
                cells.append("-")
            elif not mine:
                cells.append("not reached; %s %.3f" % (best["method"], best["bpvf"]))
            elif not best:
                cells.append("%.3f; no other" % min(mine))
            else:
                cells.append("%.3f; %s %.3f (%.2f)" % (min(mine), best["method"], best["bpvf"], min(mine) / best["bpvf"]))
        lines.append("| %g, %g | " % (kg, st) + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
