"""The study's charts (PNG + SVG): error against photons, time and leaves, and the paper's figures."""
import numpy as np

from .tables import read_csv, write_tables


def plot_all(cfg, out, charts):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    charts.mkdir(parents=True, exist_ok=True)
    rows = read_csv(out / "study.csv")
    st = cfg["study"]
    budgets = list(st["budgets"])
    colours = {"count": "C0", "multichannel": "C1", "count+multistage": "C2", "multichannel+multistage": "C3",
               "variance": "C4"}

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(charts / f"{name}.png", dpi=72)
        fig.savefig(charts / f"{name}.svg")
        plt.close(fig)

    def curves(scene, crit, col, xcol="photons"):
        rs = [r for r in rows if r["scene"] == scene and r["criterion"] == crit and r["photons"] >= budgets[0]]
        ph = sorted({r["photons"] for r in rs})
        x, m, s = [], [], []
        for p in ph:
            v = np.array([r[col] for r in rs if r["photons"] == p])
            xv = np.array([r[xcol] for r in rs if r["photons"] == p])
            if len(v) == 0:
                continue
            x.append(xv.mean()); m.append(v.mean()); s.append(v.std(ddof=1) if len(v) > 1 else 0)
        return np.array(x), np.array(m), np.array(s)

    def error_chart(ax, scene, crits, col, xcol="photons", label_suffix=""):
        for crit in crits:
            x, m, s = curves(scene, crit, col, xcol)
            if len(x) == 0:
                continue
            ax.plot(x, m, "-o", ms=3, color=colours.get(crit), label=crit + label_suffix)
            ax.fill_between(x, np.maximum(m - s, 1e-4), m + s, color=colours.get(crit), alpha=0.2)
        ax.set_xscale("log"); ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel({"photons": "photons", "seconds": "wall seconds (one rank)", "leaves": "leaves"}[xcol])

    scenes = sorted({r["scene"] for r in rows})
    for scene in scenes:
        crits = [c for c in colours if any(r["scene"] == scene and r["criterion"] == c for r in rows)]
        fig, axs = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        for ax, rep in zip(axs, ["constant", "interpolated"]):
            error_chart(ax, scene, crits, f"error_{rep}_corrected")
            ax.set_title(f"{scene}: {rep} (noise-corrected, mean ± 1 std)")
        axs[0].set_ylabel("relative RMS radiosity error"); axs[0].legend(fontsize=8)
        save(fig, f"error-vs-photons-{scene}")
        fig, axs = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        for ax, rep in zip(axs, ["constant", "interpolated"]):
            error_chart(ax, scene, crits, f"error_{rep}_corrected", xcol="seconds")
            ax.set_title(f"{scene}: {rep} error vs time")
        axs[0].set_ylabel("relative RMS radiosity error"); axs[0].legend(fontsize=8)
        save(fig, f"error-vs-time-{scene}")
        if scene != "open-floor":
            fig, ax = plt.subplots(figsize=(6, 4.5))
            for crit in crits:
                x, m, _ = curves(scene, crit, "error_interpolated_corrected", "leaves")
                ax.plot(x, m, "-o", ms=3, color=colours.get(crit), label=crit)
            for d in cfg.get("uniform", {}).get("depths", []):
                x, m, _ = curves(scene, f"uniform-d{d}", "error_interpolated_corrected", "leaves")
                if len(x):
                    ax.plot(x, m, ":s", ms=3, color="grey")
                    ax.annotate(f"uniform d{d}", (x[-1], m[-1]), fontsize=7)
            ax.set_xscale("log"); ax.set_yscale("log"); ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("leaves"); ax.set_ylabel("interpolated error (noise-corrected)")
            ax.set_title(f"{scene}: leaves vs error, {budgets[0]:.0e}..{max(budgets):.0e} photons", fontsize=9)
            ax.legend(fontsize=7)
            save(fig, f"leaves-vs-error-{scene}")
    # the paper's figures
    paper = [("figure3", "scene1", ["count", "multichannel"], ["constant"]),
             ("figure4", "scene2", ["count", "multichannel"], ["constant"]),
             ("figure5", "scene1", ["count", "count+multistage"], ["constant"]),
             ("figure10", "scene1", ["count", "count+multistage"], ["constant", "interpolated"])]
    for name, scene, crits, reps in paper:
        if scene not in scenes:
            continue
        fig, ax = plt.subplots(figsize=(6, 4.5))
        for rep in reps:
            for crit in crits:
                x, m, s = curves(scene, crit, f"error_{rep}_corrected")
                ls = "-" if rep == "constant" else "--"
                ax.plot(x, m, ls + "o", ms=3, color=colours[crit], label=f"{crit}, {rep}")
                ax.fill_between(x, np.maximum(m - s, 1e-4), m + s, color=colours[crit], alpha=0.15)
        ax.set_xscale("log"); ax.set_yscale("log"); ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel("photons"); ax.set_ylabel("relative RMS radiosity error (noise-corrected)")
        ax.set_title(f"paper {name}: {scene}", fontsize=9); ax.legend(fontsize=8)
        save(fig, f"paper-{name}")
    write_tables(cfg, out, charts)


def plot_point_study(summary, charts, peer=None):
    """Charts of scripts/point-study: per scene, the error at the point reference against photons and
    against single-rank seconds, every method (the default, +linear, the uniform grids) as run.

    Bands are +-1 standard deviation over seeds (labelled). A dashed N^-1/2 guide through each scene's
    default curve; the reference's own noise (removed from every point in quadrature) drawn as a floor;
    on open-floor the peer's fixed points (RenderPark, linear basis, one core) beside the seconds chart.
    Axes are log-log over fixed decades so curves apart by a few percent stay readable."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    charts.mkdir(parents=True, exist_ok=True)
    scenes = sorted({k[0] for k in summary})
    for scene in scenes:
        methods = sorted({k[1] for k in summary if k[0] == scene}, key=lambda m: (m.startswith("uniform"), m))
        fig, axs = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
        noise = max(v["noise"] for k, v in summary.items() if k[0] == scene)
        lo, hi = [], []
        for ax, xcol in zip(axs, ["photons", "seconds"]):
            for i, method in enumerate(methods):
                pts = sorted((k[2], v) for k, v in summary.items() if k[0] == scene and k[1] == method)
                x = np.array([v["seconds"] if xcol == "seconds" else n for n, v in pts], dtype=float)
                m = np.array([v["mean"] for _, v in pts])
                s = np.nan_to_num(np.array([v["std"] for _, v in pts]))
                uniform = method.startswith("uniform")
                style = dict(color="grey" if uniform else f"C{i}", ls=":" if uniform else "-",
                             marker="s" if uniform else "o", ms=3)
                first_grid = uniform and not any(mm.startswith("uniform") for mm in methods[:i])
                label = ("uniform grids, labelled d = depth" if first_grid else None) if uniform else method
                ax.plot(x, m, label=label, **style)
                if uniform and len(x):
                    ax.annotate(f"d{method.split('-')[1]}", (x[-1], m[-1]), fontsize=7, xytext=(3, 0),
                                textcoords="offset points")
                if not uniform and len(pts) > 1:
                    ax.fill_between(x, np.maximum(m - s, 1e-5), m + s, color=style["color"], alpha=0.2,
                                    label=f"{method}: ±1 std over {pts[0][1]['n']} seeds")
                lo.extend(m[m > 0]); hi.extend(m + s)
                if method == "default" and len(x) and xcol == "photons":
                    guide = m[0] * (x / x[0]) ** -0.5
                    ax.plot(x, guide, "k--", lw=0.8, label="N^-1/2 through the default")
            ax.axhline(noise, color="k", lw=0.8, ls="-.", label=f"reference noise {100 * noise:.2f}%")
            if peer and scene == "open-floor" and xcol == "seconds":
                ax.plot([p[0] for p in peer], [p[1] for p in peer], "k*", ms=9, label="RenderPark (linear basis)")
            ax.set_xscale("log"); ax.set_yscale("log"); ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel({"photons": "photons", "seconds": "seconds (one rank)"}[xcol])
            ax.set_title(f"{scene}: error vs {xcol}", fontsize=10)
        # Fixed decades around the data: never an axis spanning a few parts in 10^5.
        if lo:
            axs[0].set_ylim(10 ** np.floor(np.log10(min(min(lo), noise))), 10 ** np.ceil(np.log10(max(hi))))
        axs[0].set_ylabel("relative RMS error at the points\n(reference noise removed)")
        axs[1].legend(fontsize=7, loc="lower left")
        fig.tight_layout()
        fig.savefig(charts / f"point-error-{scene}.png", dpi=72)
        fig.savefig(charts / f"point-error-{scene}.svg")
        plt.close(fig)
