"""verify.json, report.md and the report's PNG figures from a `suite.Verification`.

Takes the findings; writes them. The report has a summary of every model, then one
section per model (open loop, compiler matrix, f32 against f64, faults, decision
coverage, sanitizers, closed loop for the speed controllers) with its figures, named
`<model>_<figure>.png`.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .reference import NAN_MISMATCH, ulp_distance

#: real outputs drawn in the open-loop figure (the first ones of the model)
PLOTTED_OUTPUTS = 4


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o))


def _clean(o):
    """JSON has no inf/NaN: write them as strings."""
    if isinstance(o, float) and not math.isfinite(o):
        return repr(o)
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def write_json(result, path: Path) -> Path:
    path.write_text(json.dumps(_clean(result.as_dict()), indent=2, default=_json_default) + "\n")
    return path


# --------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _real_outputs(results) -> list[str]:
    return [n for n, k in zip(results.output_names, results.output_kinds) if k == "f"][:PLOTTED_OUTPUTS]


def plot_open_loop(ref, got, vectors, precision: str, path: Path, title: str = "") -> Path:
    plt = _plt()
    names = _real_outputs(ref)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(11, 2.2 * (len(names) + 1) + 0.6),
                             sharex=True, squeeze=False)
    axes = axes[:, 0]
    steps = np.arange(ref.n_steps)
    for ax, name in zip(axes, names):
        r, g = ref.outputs[name].astype(np.float64), got.outputs[name].astype(np.float64)
        ax.plot(steps, r, lw=2.2, color="0.65", label="Python reference")
        ax.plot(steps, g, lw=0.7, color="C3", label="generated C")
        ax.set_ylabel(name)
        with np.errstate(invalid="ignore"):
            fin = np.abs(r[np.isfinite(r)])
        if fin.size and fin.max() > 1e4 * max(1e-30, float(np.median(fin)) or 1.0):
            ax.set_yscale("symlog", linthresh=1.0)
    axes[0].legend(loc="upper right", fontsize=8)
    worst = np.zeros(ref.n_steps, dtype=np.float64)
    for (_, a), (_, b) in zip(ref.signals(), got.signals()):
        dist = ulp_distance(a, b).astype(np.float64)
        dist[dist == float(NAN_MISMATCH)] = np.nan
        worst = np.fmax(worst, dist)
    axes[-1].plot(steps, worst, color="C0", lw=0.8)
    axes[-1].set_ylabel("max ULP over\nall signals")
    axes[-1].set_xlabel("step of the vector set (sequences one after another)")
    top = max(1.0, float(np.nanmax(worst)) if np.any(np.isfinite(worst)) else 1.0)
    axes[-1].set_ylim(-0.05 * top, top * 1.05)
    for start in vectors.starts():
        for ax in axes:
            ax.axvline(start, color="0.9", lw=0.5, zorder=0)
    fig.suptitle(f"{title}Open loop, {precision}: reference against C, every output and state "
                 f"element compared ({ref.n_steps} steps)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_ulp_histogram(histograms: dict, f32_vs_f64, path: Path, title: str = "") -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 2 if f32_vs_f64 is not None else 1, figsize=(12, 4.2), squeeze=False)
    ax = axes[0][0]
    width = 0.8 / max(1, len(histograms))
    for i, (label, bins) in enumerate(histograms.items()):
        counts = bins[:-1]
        labels = ["0"] + [f"{1 << k}-{(1 << (k + 1)) - 1}" if k else "1" for k in range(len(counts) - 1)]
        x = np.arange(len(counts) + 1) + i * width
        ax.bar(x, counts + [bins[-1]], width=width, label=label)
        ax.set_xticks(np.arange(len(counts) + 1) + 0.4 - width / 2)
        ax.set_xticklabels(labels + ["NaN≠"], rotation=0, fontsize=8)
    ax.set_yscale("log")
    ax.set_xlabel("ULP distance C - reference")
    ax.set_ylabel("values")
    ax.set_title(f"{title}generated C against the Python reference")
    ax.legend(fontsize=8)
    if f32_vs_f64 is not None:
        ref64, got32, valid = f32_vs_f64
        ax = axes[0][1]
        for name in _real_outputs(ref64):
            a = ref64.outputs[name][valid].astype(np.float32)
            b = got32.outputs[name][valid]
            with np.errstate(invalid="ignore", over="ignore"):
                d = ulp_distance(a, b).astype(np.float64)
            d = d[d != float(NAN_MISMATCH)]
            edges = np.concatenate(([0, 1], 2.0 ** np.arange(1, 32)))
            h, _ = np.histogram(d, bins=edges)
            ax.step(np.arange(len(h)), h, where="post", label=name)
        ax.set_yscale("log")
        ax.set_xticks(range(0, 32, 4))
        ax.set_xticklabels(["0"] + [f"2^{k - 1}" for k in range(4, 32, 4)], fontsize=8)
        ax.set_xlabel("binary32 ULPs between f32 C and the f64 reference (rounded to f32)")
        ax.set_title("f32 against f64 (measured deviation)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_closed_loop(name: str, traces: dict, path: Path, title: str = "") -> Path:
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    styles = {"f64_py": ("Python reference (f64)", "0.6", 2.4), "f64_c": ("C f64", "C3", 0.8),
              "f32_c": ("C f32", "C0", 0.6)}
    for key, (label, color, lw) in styles.items():
        tr = traces.get(key)
        if not tr:
            continue
        t = np.asarray(tr["t"])
        axes[0].plot(t, tr["omega_dm_l"], color=color, lw=lw, label=label)
        axes[1].plot(t, tr["T_cmd_l"], color=color, lw=lw, label=label)
        axes[2].plot(t, tr["T_shaft_l"], color=color, lw=lw, label=f"shaft torque, {label}")
    tr = traces.get("f64_py") or traces.get("f64_c") or traces.get("f32_c")
    if tr:
        axes[0].plot(tr["t"], tr["omega_ref_l"], color="k", lw=0.5, ls="--", label="reference (DVRRT model)")
        axes[2].plot(tr["t"], tr["T_model_l"], color="k", lw=0.5, ls="--", label="model DM load")
    axes[0].set_ylabel("DM speed, left (rad/s)")
    axes[1].set_ylabel("dyno torque cmd (N*m)")
    axes[2].set_ylabel("load (N*m)")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{title}Closed loop {name}: C in the loop against the Python reference in the loop")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_figures(result, out: Path) -> dict[str, list[str]]:
    """Every model's figures; model -> file names."""
    names: dict[str, list[str]] = {}
    for model, plots in result.plots.items():
        md = result.data["models"][model]
        title = f"{model}: "
        files = names.setdefault(model, [])
        for p in md.get("precisions", []):
            key = f"openloop_{p}"
            if key in plots:
                ref, got, vectors = plots[key]
                files.append(plot_open_loop(ref, got, vectors, p, out / f"{model}_{key}.png",
                                            title).name)
        files.append(plot_ulp_histogram(md.get("ulp_histogram", {}), plots.get("f32_vs_f64"),
                                        out / f"{model}_ulp_histogram.png", title).name)
        for key, traces in plots.items():
            if key.startswith("closedloop_"):
                files.append(plot_closed_loop(key[len("closedloop_"):], traces,
                                              out / f"{model}_{key}.png", title).name)
    return names


# --------------------------------------------------------------------------------------
# markdown
# --------------------------------------------------------------------------------------
def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if isinstance(v, float):
        if not math.isfinite(v):
            return repr(v)
        return f"{v:.3g}"
    return str(v)


def _ulp(v) -> str:
    return "NaN mismatch" if v == int(NAN_MISMATCH) else str(v)


def markdown(result, figures: dict[str, list[str]]) -> str:
    d = result.data
    L: list[str] = []
    verdict = "EQUIVALENT" if result.equivalent else "NOT EQUIVALENT"
    L += [f"# dynogen verify: {verdict}", ""]
    L += [f"dynogen {result.as_dict()['version']}, {d.get('mode')} run, models "
          f"{', '.join(d['models'])}, precisions {', '.join(d.get('precisions', []))}; "
          f"configuration: {d['config']['file']} (sha256 {d['config']['sha256'][:16]}...); "
          f"C: {d['c_sources']['origin']}.", ""]
    L += ["| model | role | checks passed | failed |", "|---|---|---|---|"]
    for name, md in d["models"].items():
        checks = result.model_checks(name)
        failed = [k for k, v in checks.items() if not v]
        L.append(f"| {name} | {md['role']} | {len(checks) - len(failed)} of {len(checks)} | "
                 f"{', '.join(failed) if failed else '-'} |")
    L.append("")
    L += ["## Build", "", f"Flags of every build: `{' '.join(d['build']['flags'])}` plus the "
          f"optimisation level; compilers: " + "; ".join(f"{k}: {v}" for k, v in d["build"]["compilers"].items())
          + ". cffi API mode, one extension per model with both precisions; structs declared "
            "from the model's signal declarations and checked against the generated header by "
            "cffi at compile time.", ""]
    L += ["| file | sha256 |", "|---|---|"]
    L += [f"| {n} | `{h[:16]}...` |" for n, h in d["c_sources"]["hand_written"].items()]
    for md in d["models"].values():
        L += [f"| {n} | `{h[:16]}...` |" for n, h in md["c_files"].items()]
    L.append("")
    for name, md in d["models"].items():
        L += _model_section(result, name, md, figures.get(name, []))
    L += ["## Timings", "", ", ".join(f"{k} {v}" for k, v in d.get("timings", {}).items()), ""]
    return "\n".join(L) + "\n"


def _model_section(result, name: str, md: dict, figures: list[str]) -> list[str]:
    L: list[str] = []
    checks = result.model_checks(name)
    ok = bool(checks) and all(checks.values())
    L += [f"## Model {name}: {'equivalent' if ok else '**NOT EQUIVALENT**'}", "",
          f"C prefix `{md['c_prefix']}`, role {md['role']}, precisions {', '.join(md['precisions'])}.", ""]
    L += ["| check | passed |", "|---|---|"]
    L += [f"| {k} | {_fmt(v)} |" for k, v in checks.items()]
    L.append("")

    v = md["vectors"]
    L += [f"### {name}: vector set", "", f"{v['steps']} steps in {len(v['sequences'])} sequences "
          f"(seed {v['seed']}, scale {v['scale']}; generator: {v['generator']}; columns "
          f"{', '.join(v['columns'])}); the state is reset at the start of each sequence.", ""]
    L += ["| sequence | steps |", "|---|---|"] + [f"| {s['label']} | {s['steps']} |" for s in v["sequences"]]
    L.append("")

    L += [f"### {name}: open loop, C against the Python reference", "",
          "Every output and every state element after every step, by ULP distance (NaN equal only "
          "to the same NaN bits; -0.0 and +0.0 are 1 ULP apart).", ""]
    precs = list(md["open_loop"])
    L += ["| signal | values | " + " | ".join(f"max ULP {p}" for p in precs) + " | first mismatch |",
          "|---|---|" + "---|" * len(precs) + "---|"]
    first = md["open_loop"][precs[0]]["signals"]
    for sig in first:
        cells, fm = [], ""
        for p in precs:
            s = md["open_loop"][p]["signals"][sig]
            cells.append(_ulp(s["max_ulp"]))
            if s["first_mismatch"] and not fm:
                m = s["first_mismatch"]
                fm = (f"{p} step {m['step']} ({m.get('where', '')}): reference {m['reference']} "
                      f"({m['reference_bits']}), C {m['got']} ({m['got_bits']})")
        L.append(f"| {sig} | {first[sig]['values']} | " + " | ".join(cells) + f" | {fm or '-'} |")
    L.append("")
    for p in precs:
        o = md["open_loop"][p]
        L.append(f"- {p} ({o['toolchain']}): {o['values_compared']} values over {o['steps']} steps, "
                 f"max {_ulp(o['max_ulp'])} ULP, {'equal' if o['equal'] else 'NOT equal'}.")
    L.append("")

    L += [f"### {name}: compiler matrix", ""]
    for p, m in md["compiler_matrix"].items():
        L += [f"{p}:", "", "| toolchain | 0 ULP vs reference | max ULP | same bytes as |", "|---|---|---|---|"]
        L += [f"| {n} | {_fmt(r['equal_to_reference'])} | {_ulp(r['max_ulp'])} | {r['same_bytes_as'] or '**differs**'} |"
              for n, r in m["toolchains"].items()]
        L.append("")

    if "f32_vs_f64" in md:
        L += [f"### {name}: f32 against f64 (measured, not a tolerance)", "", md["f32_vs_f64"]["note"] + ". "
              "ulp32: binary32 ULPs between the f32 C value and the f64 reference rounded to binary32 "
              "(large where a value crosses zero); range: max |f64 value|.", "",
              "| signal | max abs | max abs / range | median ulp32 | p99 ulp32 | max ulp32 | bit-equal share |",
              "|---|---|---|---|---|---|---|"]
        for sig, s in md["f32_vs_f64"]["signals"].items():
            if s.get("kind") != "real" or not s.get("values"):
                if s.get("kind") == "uint32":
                    L.append(f"| {sig} | {s['steps_different']} of {s['values']} steps differ | | | | | |")
                continue
            L.append(f"| {sig} | {_fmt(s['max_abs'])} | {_fmt(s['max_abs_over_scale'])} | {_fmt(s['median_ulp32'])} | "
                     f"{_fmt(s['p99_ulp32'])} | {s['max_ulp32']} | {_fmt(s['bit_equal_share'])} |")
        L.append("")

    L += [f"### {name}: bad input and faults", "", md["fault_behaviour"], ""]
    L += ["| precision | invalid steps (ok) | per input | disabled steps (ok) | recoveries (ok) | "
          "valid steps without fault flag | state finite | outputs finite | passed |",
          "|---|---|---|---|---|---|---|---|---|"]
    for p, f in md["fault_handling"].items():
        per = ", ".join(f"{k} {v}" for k, v in f["invalid_steps_per_input"].items())

        def opt(key, ok_key=None):
            if key not in f:
                return "-"
            return f"{f[key]} ({f[ok_key]})" if ok_key else _fmt(f[key])
        without = (f"{f['valid_steps_without_fault_flag']} of {f['valid_steps']}"
                   if "valid_steps_without_fault_flag" in f else "-")
        L.append(f"| {p} | {opt('fault_steps', 'fault_steps_ok') if 'fault_steps_ok' in f else f['fault_steps']} | "
                 f"{per} | {opt('disabled_steps', 'disabled_steps_ok')} | "
                 f"{opt('recovery_steps', 'recovery_steps_ok')} | {without} | "
                 f"{opt('state_always_finite')} | {opt('outputs_always_finite')} | {_fmt(f['passed'])} |")
    L += ["", "Python and C agree on every one of these steps bit for bit (open-loop comparison above).", ""]

    L += [f"### {name}: decision coverage", "",
          "Method: an instrumented build counts, for every select of the generated step (each "
          "`ops.where`, clamp, fmin/fmax and if_else, written `c ? a : b` or as a call of the "
          "emitter's select helper) and every `if`, how often its condition was true (first "
          "operand / then-branch taken) and false, and the value of every `bool` local "
          "(comparisons and logic); \"selects\" below counts both kinds. "
          "The counts are summed over a campaign: the vector set with the configured parameters "
          "and with the stress parameter sets that apply to the model (the C takes its parameters "
          "at run time), and the model's own parameter sets, some with their own short drives "
          "from reset (the table's parameters column says which), each run also compared with "
          "the reference. A select never taken one way "
          "fails the run, unless an interval analysis of the C proves its condition constant for "
          "every input, state and parameter value (dead code: listed below; `--strict-coverage` "
          "fails on it too).", ""]
    for p, c in md["coverage"].items():
        L += [f"#### {name} {p}: {'passed' if c['passed'] else '**FAILED**'}", "",
              f"{c['selects_both_ways']} of {c['selects']} selects taken both ways; "
              f"{c['selects_proved_infeasible']} proved infeasible one way; "
              f"{c['selects_not_covered']} not covered; {c['conditions_both_values']} of "
              f"{c['conditions']} conditions seen with both values; {c['steps']} steps.", ""]
        L += ["| run | parameters | steps | 0 ULP vs reference |", "|---|---|---|---|"]
        L += [f"| {r['name']} | {r['parameters']} | {r['steps']} | {_fmt(r['equal_to_reference'])} |" for r in c["runs"]]
        L += ["", "| category | selects | both ways | true | false |", "|---|---|---|---|---|"]
        L += [f"| {k} | {v['selects']} | {v['both_ways']} | {v['true']} | {v['false']} |"
              for k, v in c["by_category"].items()]
        L.append("")
        for e in c["errors"]:
            L.append(f"- ERROR: {e}")
        if c.get("both_ways_only_with_parameter_variants"):
            L += ["Taken both ways only with the stress parameter sets (with the configured "
                  "parameters one way is not reached by the vector set):", ""]
            for u in c["both_ways_only_with_parameter_variants"]:
                runs = "; ".join(f"{k}: {v[0]}/{v[1]}" for k, v in u["runs"].items())
                L.append(f"- line {u['line']} `{u['code']}` ({u['category']}): true/false per run: {runs}")
            L.append("")
        if c["uncovered_selects"]:
            L += ["Never taken one way:", ""]
            for u in c["uncovered_selects"]:
                proof = u.get("proved")
                why = (f"proved infeasible: `{proof['condition']}` is always {proof['always']} "
                       f"({proof['because']})") if proof else "**not covered by the vector set**"
                L.append(f"- line {u['line']} `{u['code']}` ({u['category']}): true {u['true']}, "
                         f"false {u['false']}; {why}")
            L.append("")
        L += ["<details><summary>every select with its counts</summary>", "",
              "| line | select | category | true | false |", "|---|---|---|---|---|"]
        L += [f"| {x['line']} | `{x['code']}` | {x['category']} | {x['true']} | {x['false']} |"
              for x in c["decisions"] if x["kind"] == "select"]
        L += ["", "</details>", ""]

    L += [f"### {name}: sanitizers", "", "Standalone C runner of the vector file (no Python in the process).", "",
          "| precision | compiler | steps | exit | sanitizer output | 0 ULP vs reference | clean |",
          "|---|---|---|---|---|---|---|"]
    for p, by in md["sanitizers"].items():
        for cc, s in by.items():
            L.append(f"| {p} | {s['compiler']} | {s['steps']} | {s['exit_status']} | "
                     f"{'none' if not s['sanitizer_output'].strip() else 'see verify.json'} | "
                     f"{_fmt(s.get('bit_identical_to_reference', False))} | {_fmt(s['clean'])} |")
    if md["sanitizers"]:
        any_s = next(iter(next(iter(md["sanitizers"].values())).values()))
        L += ["", f"Flags: `{' '.join(any_s['flags'])}`.", ""]

    if md.get("closed_loop"):
        L += [f"### {name}: closed loop", "",
              "f64: the model's C in the loop against its Python reference in the loop, every "
              "trace column bit for bit. f32: the C in the loop meets every gated target the f64 "
              "run meets, and its first samples equal the float32 Python reference in the loop. "
              "SIL: the scenario in the `dynogen sil` executable, every model's C generated "
              "from the models as they are (not from --c-dir): f64 bit for bit against the "
              "Python run, f32 the targets the f64 run meets.", ""]
    for sc, c in md.get("closed_loop", {}).items():
        L += [f"#### {name} {sc} ({c['duration_s']:g} s simulated)", ""]
        if c.get("f64"):
            cmp = c["f64"]["comparison"]
            L.append(f"- f64: C in the loop against the Python reference in the loop: "
                     + (f"**bit-identical**, {cmp['columns_compared']} columns x {cmp['samples']} samples"
                        if cmp["identical"] else f"**DIFFERENT** (first: {cmp['first_mismatch']}; columns "
                                                 f"{', '.join(cmp['mismatching_columns'][:8])})")
                     + f"; {c['f64']['seconds_c']} s with C, {c['f64']['seconds_python']} s with Python.")
        if c.get("f32"):
            w = c["f32"]["window_vs_float32_reference"]
            L.append(f"- f32: first {w['seconds']:g} s against the float32 Python reference in the loop: "
                     + ("bit-identical" if w["identical"] else f"**DIFFERENT** (first: {w['first_mismatch']})")
                     + f"; the targets the f64 run meets ({', '.join(c['f32']['targets_met_by_f64']) or 'none'}): "
                     + ("met" if c["f32"]["targets_met"] else "**NOT met**")
                     + f"; all of the paper's gated targets: {'met' if c['f32']['paper_targets_met'] else 'not met'}.")
            L += ["", "| target | figure | f32 C | f64 C (= Python) | limit | met (f32) | gated |",
                  "|---|---|---|---|---|---|---|"]
            notes = []
            for key, t in c["f32"]["targets"].items():
                f64v = c.get("f64", {}).get("targets", {}).get(key, {}).get("value")
                L.append(f"| {key} | {t['figure']} | {_fmt(t['value'])} | {_fmt(f64v) if f64v is not None else '-'} | "
                         f"{t['target']:g} | {'yes' if t['met'] else 'no'} | {'yes' if t['gated'] else 'no'} |")
                if t.get("note"):
                    notes.append(f"{'' if t['gated'] else 'not gated: '}{key}: {t['note']}")
            L += [""] + [f"- {n}" for n in notes]
        sil = c.get("sil", {})
        if sil.get("f64"):
            cmp = sil["f64"]["comparison"]
            L.append(f"- SIL executable (plant and controllers all generated C), f64, against the Python run: "
                     + (f"**bit-identical**, {cmp['columns_compared']} columns x {cmp['samples']} samples"
                        if cmp["identical"] else f"**DIFFERENT** (columns "
                                                 f"{', '.join(cmp['mismatching_columns'][:8])})")
                     + f"; loop {sil['f64']['realtime_factor']:.0f}x real time.")
        if sil.get("f32"):
            L.append("- SIL executable with the f32 controller: the targets the f64 run meets "
                     + ("met." if sil["f32"]["targets_met"] else "**NOT met**."))
        L.append("")

    L += [f"### {name}: figures", ""]
    L += [f"![{f}]({f})" for f in figures]
    L += ["", f"Timings: " + ", ".join(f"{k} {v}" for k, v in md.get("timings", {}).items()), ""]
    return L


def write_report(result, out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    figures = write_figures(result, out)
    write_json(result, out / "verify.json")
    path = out / "report.md"
    path.write_text(markdown(result, figures))
    return path
