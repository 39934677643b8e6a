#!/usr/bin/env python3
"""`ncs report DIR`: figures (PNG and SVG) and one self-contained HTML page for a run
directory (summary.json, timeseries.csv) or a campaign directory (cells.json of
`ncs sweep`). Needs matplotlib (Debian python3-matplotlib) and numpy; reads nothing from
the network and writes nothing that refers to it (the PNGs are inlined in the page, the
SVGs lie beside it)."""

import argparse
import base64
import csv
import html
import io
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as missing:
    print(f"ncs report: {missing} (Debian: apt-get install python3-matplotlib)", file=sys.stderr)
    sys.exit(3)

# Timeseries beyond this many rows are thinned for the figures (every k-th row).
MAX_PLOTTED_ROWS = 20000
MAX_INPUT_BYTES = 4 << 30


class ReportError(Exception):
    """A directory or file that cannot be reported, with what is wrong."""


def load_json(path):
    try:
        if os.path.getsize(path) > MAX_INPUT_BYTES:
            raise ReportError(f"{path}: larger than 4 GiB")
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise ReportError(f"{path}: {e}") from e


class Figures:
    """Saves each figure as PNG and SVG into a folder and remembers it for the page."""

    def __init__(self, folder):
        self.folder = folder
        self.items = []  # (title, png bytes, svg file name, caption)
        os.makedirs(folder, exist_ok=True)

    def add(self, fig, name, title, caption=""):
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
        png = buf.getvalue()
        with open(os.path.join(self.folder, name + ".png"), "wb") as f:
            f.write(png)
        fig.savefig(os.path.join(self.folder, name + ".svg"), format="svg")
        plt.close(fig)
        self.items.append((title, png, name + ".svg", caption))


def write_page(path, title, intro_rows, figures, folder_name):
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px;"
        "text-align:left}img{max-width:100%}figure{margin:2em 0}</style>",
        "</head><body>",
        f"<h1>{html.escape(title)}</h1>",
        "<table>",
    ]
    for k, v in intro_rows:
        parts.append(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(str(v))}</td></tr>")
    parts.append("</table>")
    for fig_title, png, svg, caption in figures.items:
        data = base64.b64encode(png).decode("ascii")
        parts.append(f"<figure><h2>{html.escape(fig_title)}</h2>")
        parts.append(f'<img alt="{html.escape(fig_title)}" src="data:image/png;base64,{data}">')
        parts.append(
            f"<figcaption>{html.escape(caption)} "
            f'(<a href="{html.escape(folder_name)}/{html.escape(svg)}">SVG</a>)</figcaption>'
            "</figure>"
        )
    parts.append("</body></html>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(parts) + "\n")


# ---------------------------------------------------------------- one run


def read_timeseries(path):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader)
            rows = []
            for line_no, row in enumerate(reader, start=2):
                if len(row) != len(header):
                    raise ReportError(f"{path}:{line_no}: {len(row)} fields, the header has {len(header)}")
                rows.append(row)
    except StopIteration as e:
        raise ReportError(f"{path}: empty") from e
    except OSError as e:
        raise ReportError(f"{path}: {e}") from e
    step = max(1, len(rows) // MAX_PLOTTED_ROWS)
    rows = rows[::step]

    def number(s):
        try:
            return float(s) if s != "" else math.nan
        except ValueError:
            return math.nan

    data = np.array([[number(v) for v in row] for row in rows], dtype=float).reshape(len(rows), len(header))
    return header, data


def shade_attack(ax, summary):
    a = summary.get("attack")
    if isinstance(a, dict) and isinstance(a.get("start_s"), (int, float)):
        start = float(a["start_s"])
        end = start + float(a.get("duration_s") or 0.0)
        ax.axvspan(start, end, color="tab:red", alpha=0.12, lw=0)


def columns(header, prefix):
    return [(i, h[len(prefix):]) for i, h in enumerate(header) if h.startswith(prefix)]


def stacked(figures, summary, items, draw, name, title, caption):
    """One panel per item over time, drawn by draw(ax, item) (which returns its label), the
    attack window shaded; nothing when there are no items."""
    if not items:
        return
    fig, axes = plt.subplots(len(items), 1, figsize=(9, 2.2 * len(items)), sharex=True, squeeze=False)
    for ax, item in zip(axes[:, 0], items):
        ax.set_ylabel(draw(ax, item))
        shade_attack(ax, summary)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    figures.add(fig, name, title, caption)


def report_run(directory, out_html):
    summary = load_json(os.path.join(directory, "summary.json"))
    if not isinstance(summary, dict):
        raise ReportError(f"{directory}/summary.json: not an object")
    figures = Figures(os.path.join(directory, "report"))
    ts = os.path.join(directory, "timeseries.csv")
    if os.path.exists(ts):
        header, data = read_timeseries(ts)
        t = data[:, 0]
        def overlay(prefix, truth_label, other, other_label):
            # The series `prefix.NAME` and, where the CSV has it, `other.NAME` dashed.
            def draw(ax, item):
                i, name = item
                ax.plot(t, data[:, i], lw=1, label=truth_label)
                if other + name in header:
                    ax.plot(t, data[:, header.index(other + name)], lw=0.9, ls="--", label=other_label)
                return name
            return draw

        def detector(ax, name):
            s = data[:, header.index(name + ".stat")]
            th = data[:, header.index(name + ".threshold")]
            alarm = data[:, header.index(name + ".alarm")] > 0.5
            ax.plot(t, s, lw=0.8, label="statistic")
            ax.plot(t, th, lw=1, color="k", ls=":", label="threshold")
            ax.plot(t[alarm], s[alarm], "v", color="tab:red", ms=3, label="alarm")
            if np.nanmin(np.where(np.isfinite(s), s, np.inf)) > 0 and np.nanmin(th) > 0:
                ax.set_yscale("log")
            return name

        stacked(figures, summary, columns(header, "x."), overlay("x.", "x (truth)", "xhat.", "x̂ (estimate)"),
                "states", "States and estimates",
                "True state and the estimate the estimator delivered; the attack window shaded.")
        stacked(figures, summary, [h[: -len(".stat")] for h in header if h.endswith(".stat")], detector,
                "detectors", "Detector statistics",
                "Each detector's statistic against its threshold, alarms marked.")
        stacked(figures, summary, columns(header, "u."), overlay("u.", "u applied", "u_cmd.", "u commanded"),
                "inputs", "Inputs", "The command as sent and the input the plant applied.")
    hops = []
    for name, link in sorted((summary.get("links") or {}).items()):
        if isinstance(link, dict):
            hops.append((name, link.get("latency_us")))
    hops.append(("end to end", summary.get("end_to_end_latency_us")))
    hops = [(n, h["histogram"]) for n, h in hops if isinstance(h, dict) and isinstance(h.get("histogram"), dict)]
    hops = [(n, h) for n, h in hops if sum(h.get("counts", [])) > 0]
    if hops:
        fig, axes = plt.subplots(len(hops), 1, figsize=(9, 2.0 * len(hops)), sharex=True, squeeze=False)
        for ax, (name, h) in zip(axes[:, 0], hops):
            edges = np.asarray(h["edges_us"], dtype=float)
            counts = np.asarray(h["counts"], dtype=float)
            if len(edges) != len(counts) + 1:
                raise ReportError(f"summary.json: {name}: histogram edges and counts do not match")
            ax.stairs(counts, edges, fill=True)
            ax.set_xscale("log")
            ax.set_ylabel(name)
        axes[-1, 0].set_xlabel("latency [µs]")
        figures.add(fig, "latency", "Latency per hop",
                    "Histogram of every one-way latency measured on each link and end to end "
                    "(sensor sample to the plant applying its command).")
    intro = [("scenario", summary.get("scenario")), ("mode", summary.get("mode")), ("seed", summary.get("seed")),
             ("stable", summary.get("stable")), ("cost", summary.get("cost")),
             ("expectations", "passed" if (summary.get("expect") or {}).get("passed") else "FAILED")]
    if summary.get("overrides"):
        intro.append(("--set", ", ".join(summary["overrides"])))
    if not figures.items:
        raise ReportError(f"{directory}: nothing to plot (no timeseries.csv and no latencies)")
    write_page(out_html, f"Run {summary.get('scenario')}", intro, figures, "report")
    return figures


# ---------------------------------------------------------------- a campaign


def cell_label(cell):
    s = cell.get("set") or {}
    return ", ".join(f"{k}={v}" for k, v in s.items()) or "all runs"


def numeric(values):
    try:
        return [float(v) for v in values]
    except (TypeError, ValueError):
        return None


def report_sweep(directory, out_html, ncs_binary):
    doc = load_json(os.path.join(directory, "cells.json"))
    try:
        cells = doc["cells"]
        plan = doc["plan"]
        axes = plan["axes"]
    except (KeyError, TypeError) as e:
        raise ReportError(f"{directory}/cells.json: missing {e}") from e
    figures = Figures(os.path.join(directory, "report"))
    names = []
    for c in cells:
        for d in c.get("detectors", []):
            if d["name"] not in names:
                names.append(d["name"])
    # ROC per detector, one curve per cell.
    for name in names:
        curves = [(c, d["roc"]) for c in cells for d in c.get("detectors", []) if d["name"] == name and "roc" in d]
        if not curves:
            continue
        fig, ax = plt.subplots(figsize=(5.5, 5))
        for c, roc in curves:
            # The points run from the highest threshold (0, 0) towards the lowest (1, 1).
            pfa = [0.0] + list(roc["p_false_alarm"]) + [1.0]
            pd = [0.0] + list(roc["p_detection"]) + [1.0]
            line, = ax.plot(pfa, pd, lw=1.2, label=f"{cell_label(c)} (AUC {roc['auc']:.3f})")
            op = roc["operating_point"]
            ax.plot([op["p_false_alarm"]], [op["p_detection"]], "o", color=line.get_color(), ms=5)
        ax.plot([0, 1], [0, 1], color="0.6", lw=0.8, ls=":")
        ax.set_xscale("symlog", linthresh=1e-3)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.01)
        ax.set_xlabel("P(false alarm) per sample")
        ax.set_ylabel("P(detection) per sample in the attack window")
        ax.legend(fontsize=7, loc="lower right")
        figures.add(fig, f"roc_{name}", f"ROC: {name}",
                    "Per-sample ROC from the recorded statistics over every run of each cell; "
                    "dots: the configured threshold.")
    # P(detect) and delay against the first numeric axis, one line per detector and per
    # combination of the other axes.
    for ai, axis in enumerate(axes):
        xs = numeric(axis["values"])
        if xs is None or len(xs) < 2:
            continue
        key = axis["key"]
        groups = {}
        for c in cells:
            rest = tuple((k, v) for k, v in (c.get("set") or {}).items() if k != key)
            groups.setdefault(rest, []).append(c)
        attacked = any(c.get("attacked") for c in cells)
        if attacked:
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
            for rest, cs in groups.items():
                cs = sorted(cs, key=lambda c: float(c["set"][key]))
                x = [float(c["set"][key]) for c in cs]
                suffix = (" (" + ", ".join(f"{k}={v}" for k, v in rest) + ")") if rest else ""
                for name in names:
                    ds = [next((d for d in c.get("detectors", []) if d["name"] == name), None) for c in cs]
                    if any(d is None or "p_detect" not in d for d in ds):
                        continue
                    p = [d["p_detect"]["share"] for d in ds]
                    lo = [d["p_detect"]["wilson95"][0] for d in ds]
                    hi = [d["p_detect"]["wilson95"][1] for d in ds]
                    line, = ax1.plot(x, p, "o-", lw=1.2, ms=4, label=name + suffix)
                    ax1.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
                    med = [d["detection_delay_s"]["p50"] for d in ds]
                    q10 = [d["detection_delay_s"]["p10"] for d in ds]
                    q90 = [d["detection_delay_s"]["p90"] for d in ds]
                    f = lambda v: math.nan if v is None else v  # noqa: E731
                    ax2.plot(x, [f(v) for v in med], "o-", color=line.get_color(), lw=1.2, ms=4)
                    ax2.fill_between(x, [f(v) for v in q10], [f(v) for v in q90], color=line.get_color(),
                                     alpha=0.15, lw=0)
            ax1.set_ylabel("P(detect) per run")
            ax1.set_ylim(-0.02, 1.02)
            ax1.legend(fontsize=7)
            ax2.set_ylabel("detection delay [s]")
            ax2.set_xlabel(key)
            if min(xs) > 0 and max(xs) / min(xs) >= 20:
                ax2.set_xscale("log")
            figures.add(fig, f"detection_vs_{ai}", f"Detection against {key}",
                        "P(detect) per run with its Wilson 95 % band; detection delay median with "
                        "the 10–90 % band over the detected runs.")
    # False-alarm calibration: measured rate on nominal samples against α.
    fig, ax = plt.subplots(figsize=(5.5, 5))
    plotted = False
    alphas = []
    for name in names:
        a, m, e = [], [], []
        for c in cells:
            d = next((d for d in c.get("detectors", []) if d["name"] == name), None)
            pr = d and d["false_alarm_rate"]["per_run"]
            if not pr or pr["mean"] is None:
                continue
            a.append(c["alpha"])
            m.append(pr["mean"])
            e.append(pr["ci95"] or 0.0)
        if a:
            ax.errorbar(a, m, yerr=e, fmt="o", ms=4, capsize=3, label=name)
            alphas += a
            plotted = True
    if plotted:
        lo, hi = min(alphas) / 2, max(alphas) * 2
        ax.plot([lo, hi], [lo, hi], color="0.5", ls=":", lw=1, label="rate = α")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("α (configured)")
        ax.set_ylabel("false-alarm rate on nominal samples")
        ax.legend(fontsize=7)
        figures.add(fig, "false_alarms", "False-alarm calibration",
                    "Mean of the runs' rates with a t 95 % interval over runs, per cell, against α.")
    else:
        plt.close(fig)
    # Sinopoli et al.: the filter's mean prior covariance against the arrival rate.
    for ai, axis in enumerate(axes):
        if axis["key"] != "links.sensor.impair.loss":
            continue
        pts, runaway = [], []
        for c in cells:
            lam = 1.0 - float(c["set"][axis["key"]])
            v = c.get("mean_trace_P_prior") or {}
            if v.get("mean") is not None and v.get("n") == c.get("runs"):
                pts.append((lam, v["mean"], v.get("ci95") or 0.0))
            else:  # some run's covariance overflowed: no finite mean
                runaway.append(lam)
        if len(pts) + len(runaway) < 2:
            continue
        pts.sort()
        fig, ax = plt.subplots(figsize=(7, 4.5))
        lam = [p[0] for p in pts]
        mean = [p[1] for p in pts]
        ci = [min(p[2], 0.999 * p[1]) for p in pts]  # a log axis cannot show below zero
        ax.errorbar(lam, mean, yerr=[ci, [p[2] for p in pts]], fmt="o-", ms=4, capsize=3,
                    label="mean tr P(k|k−1) over runs (t 95 %)")
        if runaway:
            top = max(mean) * 10 if mean else 1.0
            ax.plot(runaway, [top] * len(runaway), "^", color="tab:red", ms=7,
                    label="covariance overflowed in some run")
        crit = critical_arrival_rate(plan, ncs_binary)
        if crit is not None:
            ax.axvline(crit, color="tab:red", ls="--", lw=1, label=f"1 − 1/ρ(A)² = {crit:.3f}")
        ax.set_yscale("log")
        ax.set_xlabel("arrival rate λ = 1 − loss")
        ax.set_ylabel("mean trace of the prior covariance")
        ax.legend(fontsize=8)
        figures.add(fig, f"sinopoli_{ai}", "Kalman filtering with intermittent observations",
                    "Sinopoli et al. (2004): the mean covariance is bounded above the critical "
                    "arrival rate, whose lower bound 1 − 1/ρ(A)² is drawn (exact for one unstable mode).")
    intro = [("scenario", plan.get("scenario_source")), ("seeds per cell", plan.get("seeds")),
             ("first seed", plan.get("first_seed")), ("cells", len(cells)), ("runs", doc.get("runs")),
             ("grid", "; ".join(f"{a['key']} ∈ {{{', '.join(a['values'])}}}" for a in axes) or "none")]
    if not figures.items:
        raise ReportError(f"{directory}: nothing to plot")
    parquet = write_parquet(directory, cells)
    intro.append(("runs.parquet", "written (one row per run)" if parquet else
                  "not written: no pyarrow in this Python (runs.jsonl has every run)"))
    write_page(out_html, f"Campaign {plan.get('scenario_source')}", intro, figures, "report")
    return figures


def write_parquet(directory, cells):
    """runs.jsonl as DIR/runs.parquet, one row per run (its cell's keys as columns, each
    detector's counts and verdict as `NAME.field`; the histograms stay in runs.jsonl), where
    pyarrow is importable; None where it is not."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        stale = os.path.join(directory, "runs.parquet")
        if os.path.exists(stale):
            os.remove(stale)  # ours, from an earlier report: it would lack the newer runs
        return None
    cell_set = {c["cell"]: c.get("set", {}) for c in cells}
    keys = sorted({k for s in cell_set.values() for k in s})
    columns = {name: [] for name in ["run", "cell", "seed", "passed", "stable", "attacked", "cost",
                                     "mean_trace_P_prior", "max_state_deviation"]}
    for k in keys:
        columns[k] = []
    fields = ["detected", "delay_s", "alarms", "monitored", "pre_attack_alarms",
              "pre_attack_monitored", "window_alarms", "window_monitored"]
    path = os.path.join(directory, "runs.jsonl")
    with open(path, encoding="utf-8") as f:
        for line_no, line in enumerate(f, 1):
            try:
                row = json.loads(line)
                for name in ["run", "cell", "seed", "passed", "stable", "attacked", "cost",
                             "mean_trace_P_prior", "max_state_deviation"]:
                    columns[name].append(row[name])
                for k in keys:
                    columns[k].append(cell_set.get(row["cell"], {}).get(k))
                for d in row["detectors"]:
                    for field in fields:
                        columns.setdefault(f"{d['name']}.{field}", []).append(d[field])
            except (ValueError, KeyError, TypeError) as e:
                raise ReportError(f"{path}:{line_no}: {e}") from e
    n = len(columns["run"])
    if any(len(v) != n for v in columns.values()):
        raise ReportError(f"{path}: rows with different detectors")
    table = pyarrow.table(columns)
    out = os.path.join(directory, "runs.parquet")
    pyarrow.parquet.write_table(table, out + ".tmp")
    os.replace(out + ".tmp", out)
    return out


def critical_arrival_rate(plan, ncs_binary):
    """1 − 1/ρ(A_d)² from `ncs design --json` of the campaign's scenario text, if ρ > 1."""
    import subprocess
    import tempfile

    if not ncs_binary:
        return None
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(plan["scenario_text"])
        path = f.name
    try:
        res = subprocess.run([ncs_binary, "design", "--json", path], capture_output=True, text=True, timeout=300)
        design = json.loads(res.stdout)
        rho = float(max(abs(np.linalg.eigvals(np.array(design["Ad"], dtype=float)))))
    except (OSError, ValueError, KeyError, TypeError, subprocess.TimeoutExpired):
        return None
    finally:
        os.unlink(path)
    return 1.0 - 1.0 / rho**2 if rho > 1.0 else None


def main(argv):
    ap = argparse.ArgumentParser(prog="ncs report", description=__doc__)
    ap.add_argument("dir", help="a run directory (summary.json) or a campaign directory (cells.json)")
    ap.add_argument("--out", help="the HTML page (default: DIR/report.html)")
    ap.add_argument("--ncs", default=os.environ.get("NCS_BINARY"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    out = args.out or os.path.join(args.dir, "report.html")
    try:
        if os.path.exists(os.path.join(args.dir, "cells.json")):
            figs = report_sweep(args.dir, out, args.ncs)
        elif os.path.exists(os.path.join(args.dir, "summary.json")):
            figs = report_run(args.dir, out)
        else:
            raise ReportError(f"{args.dir}: neither a run (summary.json) nor a campaign (cells.json)")
    except ReportError as e:
        print(f"ncs report: {e}", file=sys.stderr)
        return 2
    print(f"ncs report: {len(figs.items)} figures in {figs.folder}/ (PNG and SVG), page {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
