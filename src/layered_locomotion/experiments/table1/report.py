"""Table I's outputs for a person: the printed table and the bar plots."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from layered_locomotion.experiments.table1.metrics import crossed_share


def _percent(value: float | None) -> str:
    return "—" if value is None else f"{100.0 * value:.0f}"


def _error(mean: float | None, std: float | None, pooled: float | None = None) -> str:
    """``mean±std`` [m] (4 decimals: the stds are ~1e-4), and the pooled std in brackets."""
    if mean is None:
        return "—"
    return f"{mean:.4f}±{std:.4f}" + (f" [{pooled:.4f}]" if pooled is not None else "")


def format_table1(cells: Sequence[Mapping[str, Any]], *, variants: Sequence[str]) -> str:
    """Table I's layout: per terrain and payload, success [%] of each variant,
    the share of its trials that crossed the stairs [%] and each variant's
    CoM-z error mean±std [m], ours next to the paper's; then the share of
    all stairs trials that crossed."""
    by_cell = {(c["terrain"], c["payload_kg"], c["variant"]): c for c in cells}
    groups = [("", ["terrain", "payload", "trials"]), (f"success % {'/'.join(variants)}", ["ours", "paper"]),
              ("crossed %", ["ours"])]
    groups += [(f"CoM-z error {variant} [m]", ["ours", "paper"]) for variant in variants]
    rows = []
    for terrain, payload in dict.fromkeys((c["terrain"], c["payload_kg"]) for c in cells):
        mine = [by_cell[(terrain, payload, v)] for v in variants]
        row = [terrain, f"{payload:g} kg", "/".join(str(c["trials"]) for c in mine),
               "/".join(_percent(c["success_rate"]) for c in mine),
               "/".join(_percent(c["paper_success_rate"]) for c in mine),
               "/".join(_percent(c.get("crossed_rate")) for c in mine)]
        for cell in mine:
            row += [_error(cell["com_z_error_mean"], cell["com_z_error_std"], cell.get("com_z_error_std_pooled")),
                    _error(cell["paper_com_z_error_mean"], cell["paper_com_z_error_std"])]
        rows.append(row)
    names = [name for _, columns in groups for name in columns]
    widths = [max(len(name), *(len(row[i]) for row in rows)) for i, name in enumerate(names)]
    top, index = [], 0
    for label, columns in groups:  # a group label spans its columns; widen the last if needed
        span = sum(widths[index: index + len(columns)]) + 2 * (len(columns) - 1)
        if len(label) > span:
            widths[index + len(columns) - 1] += len(label) - span
            span = len(label)
        top.append(label.ljust(span))
        index += len(columns)

    def line(values: Sequence[str]) -> str:
        return "  ".join(v.ljust(w) for v, w in zip(values, widths)).rstrip()

    title = ("Table I — success rate and CoM-z error over the successful trials, ours then the paper's: "
             "mean±std across trials [std pooled over time samples]")
    body = [line(row) for row in rows]
    crossed, stairs = crossed_share(cells)
    if stairs:
        body.append(f"stairs trials that crossed their pyramid: {crossed}/{stairs} ({100.0 * crossed / stairs:.0f} %)")
    return "\n".join([title, "  ".join(top).rstrip(), line(names), line(["-" * w for w in widths]), *body])


def plot_table1(out_dir: Path, cells: Sequence[Mapping[str, Any]], *, variants: Sequence[str]) -> list[Path]:
    """``table1_success.png`` and ``table1_com_z_error.png``: ours (solid) and
    the paper's (hatched) per payload, one panel per terrain."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    terrains = list(dict.fromkeys(c["terrain"] for c in cells))
    payloads = list(dict.fromkeys(c["payload_kg"] for c in cells))
    by_cell = {(c["terrain"], c["payload_kg"], c["variant"]): c for c in cells}
    colors = {"nominal": "tab:red", "stable": "tab:blue"}
    width = 0.8 / (2 * len(variants))
    paths = []
    for name, ylabel in (("success", "success rate [%]"), ("com_z_error", "CoM-z error [m]")):
        figure, axes = plt.subplots(1, len(terrains), figsize=(5.5 * len(terrains), 4), squeeze=False, sharey=True)
        for axis, terrain in zip(axes[0], terrains):
            for v_index, variant in enumerate(variants):
                color = colors.get(variant, f"C{v_index + 2}")
                for source, offset, hatch, alpha in (("ours", 0, None, 0.9), ("paper", 1, "//", 0.35)):
                    xs, ys, errs = [], [], []
                    for p_index, payload in enumerate(payloads):
                        cell = by_cell[(terrain, payload, variant)]
                        prefix = "" if source == "ours" else "paper_"
                        if name == "success":
                            value = cell[f"{prefix}success_rate"]
                            value, spread = (None if value is None else 100.0 * value), 0.0
                        else:
                            value, spread = cell[f"{prefix}com_z_error_mean"], cell[f"{prefix}com_z_error_std"]
                        if value is None:
                            continue
                        xs.append(p_index - 0.4 + width * (2 * v_index + offset + 0.5))
                        ys.append(value)
                        errs.append(spread or 0.0)
                    bars = axis.bar(
                        xs, ys, width, yerr=errs if name != "success" else None, capsize=3, color=color,
                        alpha=alpha, hatch=hatch, edgecolor=color, label=f"{variant} ({source})",
                    )
                    if name == "success":
                        axis.bar_label(bars, fmt="%.0f", fontsize=7)
            axis.set_xticks(range(len(payloads)), [f"{p:g} kg" for p in payloads])
            axis.set_title(terrain)
            axis.set_ylabel(ylabel)
            if name == "success":
                axis.set_ylim(0, 112)
            axis.grid(axis="y", alpha=0.3)
        handles, labels = axes[0][0].get_legend_handles_labels()
        figure.legend(handles, labels, loc="lower center", ncol=2 * len(variants), fontsize=8, frameon=False)
        figure.suptitle(f"Table I: {ylabel} (solid: ours, hatched: paper)")
        figure.tight_layout(rect=(0, 0.07, 1, 1))
        path = out_dir / f"table1_{name}.png"
        figure.savefig(path, dpi=110)
        plt.close(figure)
        paths.append(path)
    return paths
