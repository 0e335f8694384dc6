"""The campaign's SIL executables: built once on the client, reused by every case.

Takes the campaign; gives per controller an `Executable`: the path of the executable
`dynogen.sil.build` made (content-addressed under build/sil/<key>/, reused when the
texts are unchanged), its sha256 and the sha256 of the scheduler's C text it was built
from. Parameters go into the executable at run time as a binary file, so one build
serves every case of a controller and precision: a case re-plans the scheduler from its
own parameters and uses the executable when the scheduler's text is the same (a varied
value that changes a shape changes that text: the case is then built on its worker, by
the same content-addressed build). `check_code_independent` checks, once per campaign,
that the models' generated C of varied configurations differs from the base's only in
the parameter defaults (the `*_params_*.c` files) and the parameter hashes of the
banners; when it does not, every case is built from its own configuration.

How a worker gets the executable (`local_executable`): the task carries the client's
path, the sha256 and the bytes (scattered once to every worker, so sent once per
worker). On the client's machine the worker finds the file at the path and checks its
sha256; on a worker without that file (a cluster without a shared file system) it
writes the bytes into its own cache (DYNOGEN_CAMPAIGN_CACHE, default
<tmp>/dynogen-campaign-<uid>/<sha256>/sil, by temporary file and rename) after checking
their sha256. The executable is compiled for the client's CPU (-march=native of
`dynogen.sil.build`, or DYNOGEN_SIL_MARCH): the workers' CPUs must have its instruction set.
"""
from __future__ import annotations

import hashlib
import json
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .. import registry
from ..scenarios.definitions import build_scenario
from ..sil import build as sil_build
from ..sil import harness
from ..sil.loop import instance_params
from . import cases

_LOCAL: dict[str, str] = {}


@dataclass(frozen=True)
class Executable:
    controller: str
    precision: str
    path: str
    sha256: str
    harness_sha256: str
    key: str
    reused: bool


def sha256_file(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def harness_sha(plan) -> str:
    return hashlib.sha256(plan.c_text().encode()).hexdigest()


def plan_of(camp, controller: str, cfg, scenario_name: str):
    model = registry.get(controller)
    scenario = build_scenario(scenario_name, cfg)
    params = instance_params(model, cfg, scenario)
    return model, scenario, params, harness.plan(model, camp.precision, params)


def base_config(camp):
    from ..config import parse_config
    return parse_config(cases.config_text(camp, ()), f"{camp.path}: base configuration")


def build_executables(camp, progress=None) -> dict[str, Executable]:
    """Per controller the executable of the campaign's base configuration ([set] applied)."""
    cfg = base_config(camp)
    out = {}
    for ctl in camp.controllers:
        _m, _s, _p, plan = plan_of(camp, ctl, cfg, camp.scenarios[0])
        built = sil_build.build(plan, cfg, progress=progress)
        out[ctl] = Executable(ctl, camp.precision, str(built.exe), sha256_file(built.exe),
                              harness_sha(plan), built.key[:16], built.reused)
    return out


def _code_texts(folder: Path) -> dict[str, list[str]]:
    """The generated files of a folder without the parameter files and hash lines."""
    out = {}
    for p in sorted(folder.iterdir()):
        if p.suffix in (".c", ".h") and "_params_" not in p.name:
            out[p.name] = [ln for ln in p.read_text().splitlines() if "sha256" not in ln]
    return out


def check_code_independent(camp, progress=None) -> tuple[bool, str]:
    """(True, note) when the generated C of the first and the last variation equals the
    base's but for parameter defaults; the verdict is cached under build/sil/campaign-probe/."""
    from ..config import parse_config
    n_var = cases.n_variations(camp)
    probes = sorted({0, n_var - 1})
    texts = [cases.config_text(camp, cases.variation(camp, v)) for v in probes]
    base_text = cases.config_text(camp, ())
    if all(t == base_text for t in texts):
        return True, "no value varies"
    base = base_config(camp)
    models = {}
    for ctl in camp.controllers:
        _m, _s, _p, plan = plan_of(camp, ctl, base, camp.scenarios[0])
        for model, _p2 in plan.model_precisions():
            models[model.name] = model
    base_folders = {name: sil_build.generated_folder(m, base)[0] for name, m in models.items()}
    key = hashlib.sha256("\0".join([*texts, *(str(f.name) for f in base_folders.values())])
                         .encode()).hexdigest()[:16]
    cache = sil_build.build_root() / "campaign-probe" / f"{key}.json"
    if cache.is_file():
        verdict = json.loads(cache.read_text())
        return verdict["independent"], verdict["note"]
    if progress:
        progress(f"checking that the varied values change only the parameters of the generated "
                 f"C ({len(models)} models, variations {probes})")
    independent, note = True, "the generated C differs only in its parameter defaults"
    for v, text in zip(probes, texts):
        cfg = parse_config(text, f"{camp.path} variation {v}")
        for model in models.values():
            a = _code_texts(base_folders[model.name])
            b = _code_texts(sil_build.generated_folder(model, cfg)[0])
            if a != b:
                bad = sorted(n for n in set(a) | set(b) if a.get(n) != b.get(n))
                independent = False
                note = (f"variation {v} changes the generated C of {model.name} ({', '.join(bad)}) "
                        "beyond its parameters: every case is built from its own configuration")
                break
        if not independent:
            break
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_name(f".{cache.name}.{os.getpid()}")
    tmp.write_text(json.dumps({"independent": independent, "note": note}) + "\n")
    os.replace(tmp, cache)
    return independent, note


def cache_root() -> Path:
    env = os.environ.get("DYNOGEN_CAMPAIGN_CACHE")
    if env:
        return Path(env)
    return Path(tempfile.gettempdir()) / f"dynogen-campaign-{os.getuid()}"


def local_executable(path: str, sha: str, data: bytes | None) -> str:
    """A path on this machine of the executable with this sha256 (see the module text)."""
    if sha in _LOCAL:
        return _LOCAL[sha]
    p = Path(path)
    if p.is_file() and sha256_file(p) == sha:
        _LOCAL[sha] = str(p)
        return str(p)
    target = cache_root() / sha / "sil"
    if not (target.is_file() and sha256_file(target) == sha):
        if data is None:
            raise FileNotFoundError(f"no executable {sha[:16]} at {path} and no bytes shipped")
        got = hashlib.sha256(data).hexdigest()
        if got != sha:
            raise ValueError(f"the executable's bytes have sha256 {got[:16]}, expected {sha[:16]}")
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".sil-", dir=target.parent)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, stat.S_IRWXU | stat.S_IRGRP | stat.S_IXGRP)
        os.replace(tmp, target)
    _LOCAL[sha] = str(target)
    return str(target)
