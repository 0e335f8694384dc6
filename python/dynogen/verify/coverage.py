"""Decision coverage of a model's generated C by a vector set.

Takes an instrumented build (`cbuild.build(..., instrument=True)`, whose source went
through `instrument.instrument_source`), a vector set and the model's parameters; gives
`Coverage`: per decision how often it went each way, judged by the gate below.

Method: an instrumented build (`instrument`): the condition of every select (each
`ops.where`, fmin/fmax, clamp, if_else) and every `if` of the generated code, and the
value of every `bool` local, pass through a counting call that returns them unchanged,
so the instrumented model computes the same bits (each coverage run is itself compared
with the reference, 0 ULP). Each select counts how often its condition was true (first
operand taken) and false (second operand taken).

The gate: every select and every `if` (both "selects" below) taken both ways by the
vector set; one never taken one way fails the run. Conditions (comparisons and logic) are reported with their counts
too; they are informative (many are only ever consumed by a select that is gated).
Each decision is listed with its line in the generated file, its C text, the chain
of model-source lines it came from (the emitter's comments) and a category from the
model-source line (for the speed controllers: tuning lock, gain clamps, torque
saturation, adhesion limit, fault paths, ...; "other" where none applies).

This counts executions of the generated source lines, independently of the compiler.
gcov's branch counts of a --coverage build were the alternative; they cannot tell
the call sites of the one shared select helper apart, and they depend on how the
compiler lowers each `?:` (a branch or a conditional move).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field


#: (pattern in the origin chain, category); the first match wins
CATEGORIES = (
    (r"elementary\.exp", "exp argument clamp (25)"),
    (r"health_index|restart\[key\]", "state health: reset to Table III"),
    (r"guard_inputs", "fault path: input range check / sanitising"),
    (r"rbf_identify", "RBF base-width floor (28)"),
    (r"locked = ", "tuning lock |e| > lock_error"),
    (r"kp = ops\.where\(locked|ki = ops\.where\(locked", "tuning lock: gains inherited"),
    (r"kp_tuned = |ki_tuned = ", "gain clamp [min, max]"),
    (r"gain = ops\.fmax", "tuning: Jacobian estimate floored at 0"),
    (r"torque_band", "dyno limit / adhesion band (32)"),
    (r"windup|xi = ops\.where", "conditional integration (anti-windup)"),
    (r"u = clamp", "torque saturation clamp"),
    (r"switching = clamp", "sliding-mode switching sat(s / phi)"),
    (r"saturated = ", "status: saturated"),
    (r"adhesion_limited = ", "status: adhesion limited (32)"),
    (r"status_word|status = ", "status word bits"),
    (r"where_tree\((run|active)|new_state = \{.*ops\.where\(run", "fault/disabled path: run, or hold the state"),
    (r"outputs = |ops\.where\(run, u, ", "fault/disabled path: outputs zeroed"),
    (r"run = ", "fault/disabled path: run = valid and enabled"),
    (r"enabled = ", "fault/disabled path: enable > 0.5"),
)


def categorise(origin: list[str]) -> str:
    text = "\n".join(origin)
    for pattern, name in CATEGORIES:
        if re.search(pattern, text):
            return name
    return "other"


def parameter_variants(params: dict) -> list[tuple[str, str, dict]]:
    """The parameter sets of the coverage campaign: the configured one, and the stress
    variants whose parameters the model has (a variant is chosen by the parameter
    names it changes, so any model with them gets it).

    The generated C takes its parameters at run time (the instance struct), so the
    same code runs with every set; each run is compared with the reference too.
    - with Table III's Ki_max = +inf the upper Ki clamp can only be taken by an
      infinite Ki, and the RBF base widths (26.4, 52.9 for two nodes) are too wide for
      the exponent of (25) to reach its clamp or for (28) to drive them to the floor within the
      input ranges; the variants set a finite Ki_max, raise the width floor, and
      start the network with all widths at the floor;
    - the tuning uses max(dy/du, 0), so Kp never decreases and the lower Kp clamp is
      only reached from a Kp below its floor: a variant puts the gain floors above
      the initial gains.
    The report lists the decisions that only the variants take both ways.
    """
    out = [("configured", "the configuration's parameters", params)]
    if {"ki_initial", "ki_max", "rbf_base_width_min"} <= set(params):
        floor = params["rbf_base_width_min"]
        ki_max = 1.25 * params["ki_initial"] if params["ki_initial"] > 0 else 1.0
        out.append(("finite-ki-max, raised width floor",
                    f"ki_max = {ki_max:g}, rbf_base_width_min = {50 * floor:g}",
                    dict(params, ki_max=ki_max, rbf_base_width_min=50 * floor)))
        if "b_initial" in params:
            m = len(params["b_initial"])
            out.append(("narrow RBF at the width floor",
                        f"b_initial = {floor:g} for all {m} nodes, ki_max = {ki_max:g}",
                        dict(params, b_initial=(floor,) * m, ki_max=ki_max)))
    if {"kp_initial", "ki_initial", "ki_min"} <= set(params):
        out.append(("gain floors above the initial gains",
                    f"ki_min = {2 * params['ki_initial']:g}",
                    dict(params, ki_min=2 * params["ki_initial"])))
    return out


@dataclass
class Coverage:
    """Decision counts (summed over the runs of a campaign) of one precision."""
    precision: str
    decisions: list[dict] = field(default_factory=list)   # with true/false counts, proofs
    steps: int = 0
    file: str = ""
    runs: list[dict] = field(default_factory=list)
    strict: bool = False
    errors: list[str] = field(default_factory=list)

    @property
    def selects(self) -> list[dict]:
        return [d for d in self.decisions if d["kind"] == "select"]

    @property
    def conditions(self) -> list[dict]:
        return [d for d in self.decisions if d["kind"] == "condition"]

    @staticmethod
    def _both(d: dict) -> bool:
        return d["true"] > 0 and d["false"] > 0

    def uncovered(self, kind: str = "select") -> list[dict]:
        return [d for d in self.decisions if d["kind"] == kind and not self._both(d)]

    def variants_only(self) -> list[dict]:
        """Selects taken both ways over the campaign but not with the configured parameters."""
        first = self.runs[0]["name"] if self.runs else None
        return [d for d in self.selects if self._both(d) and first and
                not all(d.get("runs", {}).get(first, [0, 0]))]

    def infeasible(self) -> list[dict]:
        """Selects never taken one way whose condition is proved constant (dead code)."""
        return [d for d in self.uncovered() if d.get("proved")]

    def gaps(self) -> list[dict]:
        """Selects never taken one way without a proof: gaps of the vector set."""
        return [d for d in self.uncovered() if not d.get("proved")]

    @property
    def passed(self) -> bool:
        failing = self.uncovered() if self.strict else self.gaps()
        return bool(self.selects) and not failing and not self.errors

    @property
    def runs_equal(self) -> bool:
        """Every run of the campaign (all parameter sets) bit-identical to the reference."""
        return bool(self.runs) and all(r["equal_to_reference"] for r in self.runs)

    def by_category(self) -> dict[str, dict]:
        out: dict[str, dict] = {}
        for d in self.selects:
            c = out.setdefault(d["category"], {"selects": 0, "both_ways": 0, "true": 0, "false": 0})
            c["selects"] += 1
            c["both_ways"] += int(self._both(d))
            c["true"] += d["true"]
            c["false"] += d["false"]
        return out

    def summary(self) -> str:
        sel, con = self.selects, self.conditions
        text = (f"{self.precision}: {len(sel) - len(self.uncovered())}/{len(sel)} selects taken both "
                f"ways, {len(con) - len(self.uncovered('condition'))}/{len(con)} conditions both "
                f"values, over {self.steps} steps")
        if self.infeasible():
            text += (f"; {len(self.infeasible())} never taken one way and proved infeasible "
                     f"(dead code{', failing: strict' if self.strict else ''})")
        for d in self.gaps():
            way = "true" if d["true"] == 0 else "false"
            text += (f"\n  NEVER {way}: {self.file}:{d['line']} {d['code']}  "
                     f"[{d['category']}; {' / '.join(d['origin'][-2:])}]")
        for e in self.errors:
            text += f"\n  ERROR: {e}"
        return text

    def as_dict(self) -> dict:
        keys = ("id", "kind", "line", "name", "code", "category", "true", "false", "proved", "runs",
                "origin")
        return {"passed": self.passed, "runs_equal_to_reference": self.runs_equal, "strict": self.strict, "steps": self.steps, "file": self.file,
                "method": "instrumented build: every select condition and bool local counted",
                "runs": self.runs,
                "selects": len(self.selects), "selects_both_ways": len(self.selects) - len(self.uncovered()),
                "selects_proved_infeasible": len(self.infeasible()),
                "selects_not_covered": len(self.gaps()),
                "conditions": len(self.conditions),
                "conditions_both_values": len(self.conditions) - len(self.uncovered("condition")),
                "uncovered_selects": [{k: d.get(k) for k in keys} for d in self.uncovered()],
                "both_ways_only_with_parameter_variants": [
                    {k: d.get(k) for k in ("line", "code", "category", "runs")} for d in self.variants_only()],
                "errors": self.errors,
                "by_category": self.by_category(),
                "decisions": [{k: d.get(k) for k in keys} for d in self.decisions]}


def measure(build, vectors, precision: str, params: dict | None = None):
    """Run `vectors` through an instrumented build; (Coverage, C results)."""
    if not build.instrumented:
        raise ValueError("decision coverage needs a build made with instrument=True")
    build.coverage_clear(precision)
    results = build.run(vectors, precision, params)
    counts = build.coverage_counts(precision)
    decisions = []
    for d in build.conditionals[precision]:
        d = dict(d)
        d["category"] = categorise(d["origin"])
        d["false"] = int(counts[2 * d["id"]])
        d["true"] = int(counts[2 * d["id"] + 1])
        decisions.append(d)
    cov = Coverage(precision, decisions, vectors.n_steps,
                   build.sources.source(build.model, precision).name)
    return cov, results


def campaign(build, vectors, precision: str, params: dict, strict: bool = False,
             progress=None, reference=None, cfg=None) -> Coverage:
    """Decision coverage of `vectors` over the parameter variants, summed; every run
    also compared with the Python reference (0 ULP; `reference`: the run with the
    configured parameters, if already made); never-taken ways checked against the
    interval proof (`intervals.constant_conditions`). The model's own parameter sets
    (`Model.coverage_params`, given `cfg`) join the variants: (name, description,
    params) runs `vectors`; (name, description, params, drives) runs its own input
    sequences instead, `drives` = [(label, rows)], each from reset (a set made for a
    few decisions, e.g. of the reset's lookups, needs no long vector set)."""
    from . import intervals
    from .reference import compare_results, run_reference, step_labeler
    from .vectors import parts_to_vectors

    model = build.model
    text = build.sources.source(model, precision).read_text("utf-8")
    proofs = intervals.constant_conditions(text, precision, f"{model.c_prefix}_step_{precision}")
    total: Coverage | None = None
    runs = []
    variants = parameter_variants(params)
    if model.coverage_params is not None and cfg is not None:
        variants += list(model.coverage_params(cfg))
    names = tuple(s.name for s in model.inputs)
    for i, (name, description, pv, *drives) in enumerate(variants):
        if progress:
            progress(f"{model.name} {precision}: decision coverage, {name} parameters")
        vs = parts_to_vectors(names, drives[0], vectors.seed) if drives else vectors
        cov, got = measure(build, vs, precision, pv)
        ref = reference if (i == 0 and reference is not None) else \
            run_reference(model, vs, precision, params=pv)
        cmp = compare_results(ref, got, step_labeler(vs))
        inputs = ("own drives from reset: " + ", ".join(label for label, _ in drives[0])) \
            if drives else "the vector set"
        runs.append({"name": name, "parameters": description + (f"; {inputs}" if drives else ""),
                     "steps": vs.n_steps, "inputs": inputs,
                     "equal_to_reference": cmp.equal, "max_ulp": cmp.max_ulp,
                     "summary": cmp.summary(limit=2)})
        for e in cov.decisions:
            e["runs"] = {name: [e["true"], e["false"]]}
        if total is None:
            total = cov
        else:
            for d, e in zip(total.decisions, cov.decisions):
                d["true"] += e["true"]
                d["false"] += e["false"]
                d["runs"][name] = [e["true"], e["false"]]
            total.steps += cov.steps
    assert total is not None
    total.runs, total.strict = runs, strict
    apply_proofs(total, proofs)
    return total


def apply_proofs(cov: Coverage, proofs: dict[str, dict]) -> None:
    """Attach the interval proofs to the selects whose condition they cover, and record an
    error for any proof the counts contradict (a way proved impossible but observed)."""
    for d in cov.decisions:
        cond = d["condition"]
        proof = proofs.get(cond)
        if proof is None:
            continue
        d["proved"] = {"condition": cond, "always": proof["value"], "because": proof["why"]}
        seen_other_way = d["false"] if proof["value"] else d["true"]
        if seen_other_way:
            cov.errors.append(f"interval proof wrong: {cond} proved always {proof['value']} but "
                              f"observed {'false' if proof['value'] else 'true'} "
                              f"{seen_other_way} times ({cov.file}:{d['line']})")
