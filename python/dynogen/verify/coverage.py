"""Decision coverage of the generated C by a vector set.

Method: an instrumented build. The emitter writes one single-assignment statement
per line, so every decision of the generated code is one line of one of these forms:

    const float64_t t62 = dynogen_sel_f64(c61, t60, (-708.0));   a select: each
    const float64_t t62 = c61 ? t60 : (-708.0);                  `ops.where`, fmin/fmax,
                                                                 clamp, if_else
    const bool c563 = dynogen_or_f64(c560, c562);                a condition
    const bool c560 = (par_lock_error < t29);                    (logic, comparison)

    if (c24) {                                                   a branch: the step
                                                                 runs or holds the state
(the emitter puts the `c ? a : b` itself into a small static helper, `dynogen_sel_*`,
called once per select). `instrument_source` copies the generated source and wraps
the condition of every select and every `if`, and the value of every `bool` local, in
a counting call:

    const float64_t t62 = dynogen_sel_f64(dynogen_cov_hit_f64(7u, c61), t60, (-708.0));

The call returns its argument unchanged, so the instrumented controller computes the
same bits (the coverage run is itself compared with the reference, 0 ULP). Each
select counts how often its condition was true (first operand taken) and false
(second operand taken).

The gate: every select and every `if` (both "selects" below) taken both ways by the
vector set; one never taken one way fails the run. Conditions (comparisons and logic) are reported with their counts
too; they are informative (many are only ever consumed by a select that is gated).
Each decision is listed with its line in the generated file, its C text, the chain
of model-source lines it came from (the emitter's comments) and a category (tuning
lock, gain clamps, torque saturation, adhesion limit, fault paths, ...).

This counts executions of the generated source lines, independently of the compiler.
gcov's branch counts of a --coverage build were the alternative; they cannot tell
the call sites of the one shared select helper apart, and they depend on how the
compiler lowers each `?:` (a branch or a conditional move).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

_SELECT = re.compile(r"^(?P<ind>\s*)const (?P<type>\w+) (?P<name>\w+) = "
                     r"(?P<cond>[^?;]+?) \? (?P<a>[^?:;]+) : (?P<b>[^?:;]+);\s*$")
_SELECT_CALL = re.compile(r"^(?P<ind>\s*)const (?P<type>\w+) (?P<name>\w+) = "
                          r"(?P<fn>dynogen_sel[uc]?_f(?:32|64))\((?P<cond>[^,()]+), (?P<rest>[^;]+)\);\s*$")
_BOOL = re.compile(r"^(?P<ind>\s*)const bool (?P<name>\w+) = (?P<expr>[^?;]+);\s*$")
_COMMENT = re.compile(r"^\s*/\* (?P<text>.*) \*/\s*$")
#: an emitter comment naming a model-source line: "[(eq) ]module.function line N: code"
_ORIGIN = re.compile(r"^(?:\(\d+\)(?:-\(\d+\))?\s+)*[A-Za-z_]\w*\.[A-Za-z_]\w* line \d+")
_IF = re.compile(r"^(?P<ind>\s*)if \((?P<cond>[^()]+)\) \{\s*$")
_FUNC = re.compile(r"^void (?P<name>\w+)\(")

#: (pattern in the origin chain, category); the first match wins
CATEGORIES = (
    (r"elementary\.exp", "exp argument clamp (25)"),
    (r"guard_inputs", "fault path: input range check / sanitising"),
    (r"rbf_identify", "RBF base-width floor (28)"),
    (r"locked = ", "tuning lock |e| > lock_error"),
    (r"kp = ops\.where\(locked|ki = ops\.where\(locked", "tuning lock: gains inherited"),
    (r"kp_tuned = |ki_tuned = ", "gain clamp [min, max]"),
    (r"gain = ops\.fmax", "tuning: Jacobian estimate floored at 0"),
    (r"torque_band", "dyno limit / adhesion band (32)"),
    (r"windup|xi = ops\.where", "conditional integration (anti-windup)"),
    (r"u = clamp", "torque saturation clamp"),
    (r"saturated = ", "status: saturated"),
    (r"adhesion_limited = ", "status: adhesion limited (32)"),
    (r"status_word|status = ", "status word bits"),
    (r"where_tree\(run", "fault/disabled path: run, or hold the state"),
    (r"outputs = ", "fault/disabled path: outputs zeroed"),
    (r"run = ", "fault/disabled path: run = valid and enabled"),
    (r"enabled = ", "fault/disabled path: enable > 0.5"),
)


def categorise(origin: list[str]) -> str:
    text = "\n".join(origin)
    for pattern, name in CATEGORIES:
        if re.search(pattern, text):
            return name
    return "other"


def instrument_source(text: str, precision: str) -> tuple[str, list[dict]]:
    """(instrumented C text, decisions) for one generated controller source."""
    sfx = "_" + precision
    hit = f"dynogen_cov_hit{sfx}"
    lines = text.split("\n")
    decisions: list[dict] = []
    out_lines: list[str] = []
    stack: dict[int, str] = {}
    function = ""
    for lineno, line in enumerate(lines, start=1):
        fm = _FUNC.match(line)
        if fm:
            function = fm.group("name")
            stack = {}
        cm = _COMMENT.match(line)
        if cm:
            ctext = cm.group("text")
            depth = 0
            while ctext.startswith("> "):
                depth += 1
                ctext = ctext[2:]
            if _ORIGIN.match(ctext):          # other comments (sections, stores) are not origins
                stack = {d: t for d, t in stack.items() if d < depth}
                stack[depth] = ctext
            out_lines.append(line)
            continue
        im = _IF.match(line)
        if im:
            ident = len(decisions)
            origin = [stack[d] for d in sorted(stack)]
            decisions.append({
                "id": ident, "kind": "select", "form": "if", "line": lineno, "function": function,
                "name": f"if@{lineno}", "code": line.strip(), "condition": im.group("cond").strip(),
                "origin": origin, "category": categorise(origin)})
            out_lines.append(f"{im.group('ind')}if ({hit}({ident}u, {im.group('cond')})) {{")
            continue
        sm = _SELECT.match(line)
        cm_ = None if sm else _SELECT_CALL.match(line)
        bm = None if (sm or cm_) else _BOOL.match(line)
        if line.count("?") > 1 and not line.lstrip().startswith("/*"):
            raise ValueError(f"line {lineno}: more than one '?' in a statement: {line.strip()}")
        if sm or cm_ or bm:
            ident = len(decisions)
            origin = [stack[d] for d in sorted(stack)]
            m = sm or cm_ or bm
            decisions.append({
                "id": ident, "kind": "condition" if bm else "select",
                "form": "bool" if bm else "?:" if sm else "call", "line": lineno,
                "function": function, "name": m.group("name"), "code": line.strip(),
                "condition": (sm or cm_).group("cond").strip() if (sm or cm_) else m.group("name"),
                "origin": origin, "category": categorise(origin),
            })
            if sm:
                cond = sm.group("cond")
                line = (f"{sm.group('ind')}const {sm.group('type')} {sm.group('name')} = "
                        f"{hit}({ident}u, {cond}) ? {sm.group('a')} : {sm.group('b')};")
            elif cm_:
                line = (f"{cm_.group('ind')}const {cm_.group('type')} {cm_.group('name')} = "
                        f"{cm_.group('fn')}({hit}({ident}u, {cm_.group('cond')}), {cm_.group('rest')});")
            else:
                line = f"{bm.group('ind')}const bool {bm.group('name')} = {hit}({ident}u, {bm.group('expr')});"
        out_lines.append(line)
    n = max(1, len(decisions))
    prologue = f"""
/* ---- decision-coverage instrumentation (dynogen.verify.coverage) ---- */
static uint64_t dynogen_cov_counts{sfx}[{2 * n}u];
static bool {hit}(uint32_t id, bool c);
uint32_t dynogen_cov_size{sfx}(void);
void dynogen_cov_read{sfx}(uint64_t *counts);
void dynogen_cov_clear{sfx}(void);
static bool {hit}(uint32_t id, bool c)
{{
    dynogen_cov_counts{sfx}[(2u * id) + (c ? 1u : 0u)] += 1u;
    return c;
}}
uint32_t dynogen_cov_size{sfx}(void)
{{
    return {len(decisions)}u;
}}
void dynogen_cov_read{sfx}(uint64_t *counts)
{{
    uint32_t i;
    for (i = 0u; i < {2 * n}u; i++) {{
        counts[i] = dynogen_cov_counts{sfx}[i];
    }}
}}
void dynogen_cov_clear{sfx}(void)
{{
    uint32_t i;
    for (i = 0u; i < {2 * n}u; i++) {{
        dynogen_cov_counts{sfx}[i] = 0u;
    }}
}}
"""
    # after the last #include
    last_inc = max(i for i, ln in enumerate(out_lines) if ln.startswith("#include"))
    out_lines.insert(last_inc + 1, prologue)
    return "\n".join(out_lines), decisions


def parameter_variants(params: dict) -> list[tuple[str, str, dict]]:
    """The parameter sets of the coverage campaign: the configured one, and two
    stress variants that make the configuration-dependent decisions reachable.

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
    m = len(params["b_initial"])
    floor = params["rbf_base_width_min"]
    ki_max = 1.25 * params["ki_initial"] if params["ki_initial"] > 0 else 1.0
    return [
        ("configured", "the configuration's parameters (Table III)", params),
        ("finite-ki-max, raised width floor",
         f"ki_max = {ki_max:g}, rbf_base_width_min = {50 * floor:g}",
         dict(params, ki_max=ki_max, rbf_base_width_min=50 * floor)),
        ("narrow RBF at the width floor",
         f"b_initial = {floor:g} for all {m} nodes, ki_max = {ki_max:g}",
         dict(params, b_initial=(floor,) * m, ki_max=ki_max)),
        ("gain floors above the initial gains",
         f"kp_min = {2 * params['kp_initial']:g}, ki_min = {2 * params['ki_initial']:g}",
         dict(params, kp_min=2 * params["kp_initial"], ki_min=2 * params["ki_initial"])),
    ]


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
    from .backtoback import run_c

    if not build.instrumented:
        raise ValueError("decision coverage needs a build made with instrument=True")
    lib = build.lib
    getattr(lib, f"dynogen_cov_clear_{precision}")()
    results = run_c(build, vectors, precision, params)
    n = int(getattr(lib, f"dynogen_cov_size_{precision}")())
    counts = np.zeros(2 * max(1, n), dtype=np.uint64)
    getattr(lib, f"dynogen_cov_read_{precision}")(build.ffi.from_buffer("uint64_t[]", counts))
    decisions = []
    for d in build.conditionals[precision]:
        d = dict(d)
        d["false"] = int(counts[2 * d["id"]])
        d["true"] = int(counts[2 * d["id"] + 1])
        decisions.append(d)
    cov = Coverage(precision, decisions, vectors.n_steps, f"dynogen_ctrl_{precision}.c")
    return cov, results


def campaign(build, vectors, precision: str, params: dict, strict: bool = False,
             progress=None) -> Coverage:
    """Decision coverage of `vectors` over the parameter variants, summed; every run
    also compared with the Python reference (0 ULP); never-taken ways checked
    against the interval proof (`intervals.constant_conditions`)."""
    from . import intervals
    from .reference import compare_results, run_reference, step_labeler

    text = (build.sources.generated / f"dynogen_ctrl_{precision}.c").read_text("utf-8")
    proofs = intervals.constant_conditions(text, precision)
    total: Coverage | None = None
    runs = []
    for name, description, pv in parameter_variants(params):
        if progress:
            progress(f"{precision} decision coverage: {name}")
        cov, got = measure(build, vectors, precision, pv)
        cmp = compare_results(run_reference(vectors, precision, params=pv), got, step_labeler(vectors))
        runs.append({"name": name, "parameters": description, "steps": vectors.n_steps,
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
