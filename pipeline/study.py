"""Studies: many independent model evaluations, sampled and analysed with SALib, run on Dask.

``python -m pipeline study --config configs/studies/<x>.toml [--scheduler ADDRESS]
[--workers N]`` reads a study file (TOML; docs/studies.md), validates it completely
before anything is written, draws the samples (SALib's Morris trajectories for
``method = "morris"``; for ``method = "bands"``, independent draws from the stated
distributions, mapped by SALib's ``scale_samples``), evaluates the model of
:mod:`pipeline.study_models` at every sample, and writes the analysis to
``results/studies/<name>/``.

Execution: a Dask ``distributed`` LocalCluster (processes, one thread each) by default,
a running scheduler with ``--scheduler``, or in this process with ``--workers 0``.
Every finished evaluation is written at once, atomically, to one JSON file of the cache
(``build/studies/<name>/cache/<key>.json``); the key hashes the model, its source code,
its fixed context (resolved base config, fits bytes) and the sample's input values, so a
killed study rerun recomputes nothing finished and a code or config change recomputes
everything. The analysis reads the evaluations in sample order: a parallel run writes
the same bytes as a serial one.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline import paths
from pipeline.config import ConfigError, load_toml
from pipeline.io import write_csv, write_json
from pipeline.study_models import MODELS, Model, model_code_hash

__all__ = ["Study", "StudyInput", "load_study", "run", "sample"]

METHODS = {
    "morris": {"trajectories": None, "levels": 4, "seed": None},
    "bands": {"samples": None, "seed": None},
}
DISTRIBUTIONS = ("uniform", "loguniform", "normal")
_INPUT_KEYS = {"name", "range", "reason", "distribution", "mean", "sd"}
_TOP_KEYS = {"name", "method", "model", "inputs", "reference"}
#: percentiles of the band (%)
BAND = (5.0, 50.0, 95.0)


@dataclass(frozen=True)
class StudyInput:
    """One sampled input: its range (input units), distribution and why."""

    name: str
    low: float
    high: float
    reason: str
    distribution: str = "uniform"
    mean: float | None = None
    sd: float | None = None

    def salib(self) -> tuple[list[float], str]:
        """(bounds, dist) in SALib's problem format; a normal is truncated to the range."""
        if self.distribution == "normal":
            return [self.low, self.high, self.mean, self.sd], "truncnorm"
        if self.distribution == "loguniform":
            return [self.low, self.high], "logunif"
        return [self.low, self.high], "unif"


@dataclass(frozen=True)
class Study:
    """A validated study file."""

    name: str
    path: Path
    method: str
    settings: dict[str, Any]  # the method's settings (trajectories, levels, samples, seed)
    model: Model
    model_settings: dict[str, Any]
    inputs: tuple[StudyInput, ...]
    reference: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        return [i.name for i in self.inputs]

    def problem(self) -> dict[str, Any]:
        """SALib's problem dict."""
        bounds, dists = zip(*(i.salib() for i in self.inputs), strict=True)
        return {"num_vars": len(self.inputs), "names": self.names, "bounds": list(bounds),
                "dists": list(dists)}


# ------------------------------------------------------------- study files ---


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where} = {value!r}: must be a finite number")
    return float(value)


def _integer(where: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{where} = {value!r}: must be an integer >= {low}")
    return value


def _input(model: Model, i: int, raw: Any, method: str) -> StudyInput:
    where = f"inputs[{i}]"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: must be a table [[inputs]]")
    unknown = sorted(set(raw) - _INPUT_KEYS)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key (allowed: "
                          f"{', '.join(sorted(_INPUT_KEYS))})")
    name = raw.get("name")
    if name not in model.inputs:
        raise ConfigError(f"{where}.name = {name!r}: unknown input of model {model.name!r} "
                          f"(known: {', '.join(model.inputs)})")
    where = f"inputs[{i}] ({name})"
    reason = raw.get("reason")
    if not isinstance(reason, str) or not reason.strip():
        raise ConfigError(f"{where}.reason: required: say why the range is what it is")
    rng = raw.get("range")
    if not (isinstance(rng, list) and len(rng) == 2):
        raise ConfigError(f"{where}.range: needs [low, high]")
    low, high = (_number(f"{where}.range", v) for v in rng)
    if not low < high:
        raise ConfigError(f"{where}.range = [{low:g}, {high:g}]: empty or inverted "
                          "(need low < high)")
    lo_ok, hi_ok = model.inputs[name]
    if not (lo_ok < low and high < hi_ok):
        raise ConfigError(f"{where}.range = [{low:g}, {high:g}]: must lie inside "
                          f"({lo_ok:g}, {hi_ok:g}) for model {model.name!r}")
    dist = raw.get("distribution", "uniform")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.distribution = {dist!r}: must be one of "
                          f"{', '.join(map(repr, DISTRIBUTIONS))}")
    if method == "morris" and dist != "uniform":
        raise ConfigError(f"{where}.distribution = {dist!r}: Morris screening samples the "
                          "range uniformly (use method 'bands' for distributions)")
    if dist == "loguniform" and low <= 0:
        raise ConfigError(f"{where}.range = [{low:g}, {high:g}]: a log-uniform input needs "
                          "low > 0")
    mean = sd = None
    if dist == "normal":
        mean = _number(f"{where}.mean", raw.get("mean"))
        sd = _number(f"{where}.sd", raw.get("sd"))
        if sd <= 0:
            raise ConfigError(f"{where}.sd = {sd:g}: must be > 0")
        if not low <= mean <= high:
            raise ConfigError(f"{where}.mean = {mean:g}: must lie in range [{low:g}, {high:g}]")
    elif "mean" in raw or "sd" in raw:
        raise ConfigError(f"{where}: mean/sd are for distribution = 'normal' only")
    return StudyInput(name, low, high, reason.strip(), dist, mean, sd)


def parse_study(raw: dict[str, Any], path: Path) -> Study:
    """Validate a parsed study file; every problem is a one-line ConfigError."""
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown key (allowed: {', '.join(sorted(_TOP_KEYS))})")
    name = raw.get("name")
    if not (isinstance(name, str) and name.replace("-", "").replace("_", "").isalnum()):
        raise ConfigError(f"name = {name!r}: must be a string of letters, digits, '-' or '_'")
    meth = raw.get("method")
    if not isinstance(meth, dict):
        raise ConfigError("method: required table [method] is missing")
    method = meth.get("name")
    if method not in METHODS:
        raise ConfigError(f"method.name = {method!r}: unknown method (known: "
                          f"{', '.join(map(repr, METHODS))})")
    allowed = METHODS[method]
    extra = sorted(set(meth) - set(allowed) - {"name"})
    if extra:
        raise ConfigError(f"method.{extra[0]}: unknown key for {method!r} (allowed: "
                          f"{', '.join(allowed)})")
    settings = {}
    for key, default in allowed.items():
        if key not in meth and default is None:
            raise ConfigError(f"method.{key}: required for method {method!r}")
        low = 0 if key == "seed" else 2
        settings[key] = _integer(f"method.{key}", meth.get(key, default), low)
    mod = raw.get("model")
    if not isinstance(mod, dict):
        raise ConfigError("model: required table [model] is missing")
    model = MODELS.get(mod.get("name"))
    if model is None:
        raise ConfigError(f"model.name = {mod.get('name')!r}: unknown model (known: "
                          f"{', '.join(map(repr, MODELS))})")
    extra = sorted(set(mod) - set(model.settings) - {"name"})
    if extra:
        raise ConfigError(f"model.{extra[0]}: unknown key for model {model.name!r} (allowed: "
                          f"{', '.join(model.settings)})")
    model_settings = {k: mod.get(k, v) for k, v in model.settings.items()}
    items = raw.get("inputs")
    if not isinstance(items, list) or not items:
        raise ConfigError("inputs: needs at least one [[inputs]] table")
    inputs = tuple(_input(model, i, r, method) for i, r in enumerate(items))
    names = [i.name for i in inputs]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise ConfigError(f"inputs: {dup!r} is given twice")
    if method == "morris" and len(inputs) < 2:
        raise ConfigError("inputs: Morris screening needs at least two inputs")
    reference = raw.get("reference", {})
    if not isinstance(reference, dict):
        raise ConfigError("reference: must be a table [reference]")
    return Study(name, path, method, settings, model, model_settings, inputs, reference)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (docs/studies.md)."""
    path = Path(path)
    return parse_study(load_toml(path), path)


# ---------------------------------------------------------------- sampling ---


def sample(study: Study) -> np.ndarray:
    """The study's sample matrix, shape (n, k), input units; fixed by the seed."""
    if study.method == "morris":
        from SALib.sample import morris

        s = study.settings
        return morris.sample(study.problem(), s["trajectories"], num_levels=s["levels"],
                             seed=s["seed"])
    # Plain Monte Carlo, not a Latin hypercube: the first n rows of a sample of N are the
    # sample of n with the same seed, so the band can be recomputed on any prefix (the
    # convergence check) and a study stopped early still holds a valid sample.
    from SALib.util import scale_samples

    rng = np.random.default_rng(study.settings["seed"])
    unit = rng.random((study.settings["samples"], len(study.inputs)))
    return scale_samples(unit, study.problem())


# ------------------------------------------------------------------- cache ---


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)


def cache_key(base: str, inputs: dict[str, float]) -> str:
    """Key of one evaluation: ``base`` (model, code, context) and the inputs' exact values."""
    exact = {k: float(v).hex() for k, v in inputs.items()}
    return hashlib.sha256(_canonical({"base": base, "inputs": exact}).encode()).hexdigest()[:32]


def _context_base(study: Study, context: dict, root: Path) -> str:
    fingerprint = context.get("fingerprint", context)
    return hashlib.sha256(_canonical({
        "model": study.model.name,
        "code": model_code_hash(study.model, root),
        "context": fingerprint,
    }).encode()).hexdigest()


def _read_cached(path: Path) -> tuple[dict[str, float] | None, float]:
    """(outputs, seconds the evaluation took) of a cache record, (None, 0) if absent."""
    try:
        rec = json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None, 0.0  # an unreadable record is recomputed (writes are atomic, so: none)
    return rec.get("outputs"), float(rec.get("cpu_seconds", math.nan))


# --------------------------------------------------------------- execution ---


@dataclass(frozen=True)
class RunInfo:
    """How a run went: sample rows, distinct points among them (Morris trajectories may
    revisit a point), distinct evaluations computed now and found in the cache, wall time (s)."""

    samples: int
    distinct: int
    computed: int
    cached: int
    seconds: float
    eval_seconds: float  # CPU seconds of the distinct evaluations computed now
    mean_eval_seconds: float  # mean CPU seconds of one distinct evaluation (cached included)


def _timed_evaluate(model_name: str, context: dict, inputs: dict) -> tuple[dict, float]:
    """One evaluation and the CPU seconds it took (its cost, whatever else runs beside it)."""
    from pipeline.study_models import evaluate

    t0 = time.process_time()
    out = evaluate(model_name, context, inputs)
    return out, time.process_time() - t0


def _store(cache_dir: Path, key: str, inputs: dict, outputs: dict, seconds: float) -> None:
    write_json(cache_dir / f"{key}.json", {"inputs": inputs, "outputs": outputs,
                                           "cpu_seconds": round(seconds, 3)})


def _progress(total: int, initial: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="eval", file=sys.stderr,
                mininterval=2.0)


def evaluate_all(study: Study, X: np.ndarray, context: dict, cache_dir: Path,
                 workers: int = 2, scheduler: str | None = None,
                 root: Path = paths.ROOT) -> tuple[list[dict[str, float]], RunInfo]:
    """Outputs of every row of X (in row order), from the cache or computed now."""
    t0 = time.perf_counter()
    base = _context_base(study, context, root)
    rows = [dict(zip(study.names, map(float, x), strict=True)) for x in X]
    keys = [cache_key(base, r) for r in rows]
    records = {k: _read_cached(cache_dir / f"{k}.json") for k in set(keys)}
    results: list[dict | None] = [records[k][0] for k in keys]
    seconds = {k: sec for k, (out, sec) in records.items() if out is not None}
    todo = [i for i, r in enumerate(results) if r is None]
    # identical samples (Morris trajectories may repeat a point) are computed once
    first: dict[str, int] = {}
    for i in todo:
        first.setdefault(keys[i], i)
    unique = list(first.values())
    cached = len(set(keys)) - len(unique)
    eval_seconds = 0.0
    bar = _progress(len(rows), len(rows) - len(todo), study.name)
    done_keys: dict[str, dict] = {}
    try:
        if unique and workers == 0 and scheduler is None:
            for i in unique:
                out, sec = _timed_evaluate(study.model.name, context, rows[i])
                _store(cache_dir, keys[i], rows[i], out, sec)
                done_keys[keys[i]] = out
                eval_seconds += sec
                seconds[keys[i]] = sec
                bar.update(sum(1 for j in todo if keys[j] == keys[i]))
        elif unique:
            for i, out, sec in _dask_map(study, context, rows, unique, workers, scheduler):
                _store(cache_dir, keys[i], rows[i], out, sec)
                done_keys[keys[i]] = out
                eval_seconds += sec
                seconds[keys[i]] = sec
                bar.update(sum(1 for j in todo if keys[j] == keys[i]))
    finally:
        bar.close()
    for i in todo:
        results[i] = done_keys[keys[i]]
    info = RunInfo(len(rows), len(set(keys)), len(unique), cached, time.perf_counter() - t0,
                   eval_seconds, _mean_finite(list(seconds.values())))
    return results, info  # type: ignore[return-value]


def _mean_finite(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def _dask_map(study: Study, context: dict, rows: list[dict], todo: list[int], workers: int,
              scheduler: str | None):
    """Yield (row index, outputs, seconds) as the evaluations finish on a Dask cluster."""
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")  # inherited by the worker processes
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        ctx = client.scatter(context, broadcast=True)
        # earlier samples first, so that a study stopped early holds a complete prefix
        futures = {client.submit(_timed_evaluate, study.model.name, ctx, rows[i], pure=False,
                                 priority=len(rows) - i): i for i in todo}
        for fut, (out, sec) in as_completed(futures, with_results=True):
            yield futures[fut], out, sec
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------- analyses ---


def _outputs_matrix(results: list[dict[str, float]], name: str) -> np.ndarray:
    return np.array([r[name] for r in results], float)


def write_samples(study: Study, X: np.ndarray, results: list[dict[str, float]],
                  out_dir: Path) -> None:
    """samples.csv: every evaluation, inputs and outputs, in sample order."""
    outs = list(results[0])
    rows = [[i, *map(float, x), *(r[o] for o in outs)] for i, (x, r) in
            enumerate(zip(X, results, strict=True))]
    write_csv(out_dir / "samples.csv", ["index", *study.names, *outs], rows)


def analyse_morris(study: Study, X: np.ndarray, results: list[dict[str, float]],
                   targets: list[tuple[float, str, float | None]]) -> list[list[Any]]:
    """Rows of morris.csv: input, diameter_mm, mu_star_mm, sigma_mm, mu_mm, mu_star_conf_mm.

    Elementary effects per unit of the normalised range (SALib's convention): for an input
    acting linearly, μ* is the change of the tip deflection across the input's whole range.
    """
    from SALib.analyze import morris

    rows = []
    for d_mm, name, _ in targets:
        Y = _outputs_matrix(results, name)
        Si = morris.analyze(study.problem(), X, Y, num_levels=study.settings["levels"],
                            seed=study.settings["seed"])
        for k, inp in enumerate(study.names):
            rows.append([inp, d_mm, float(Si["mu_star"][k]), float(Si["sigma"][k]),
                         float(Si["mu"][k]), float(Si["mu_star_conf"][k])])
    return rows


MORRIS_COLUMNS = ("input", "diameter_mm", "mu_star_mm", "sigma_mm", "mu_mm", "mu_star_conf_mm")
BANDS_COLUMNS = ("diameter_mm", "p05_mm", "p50_mm", "p95_mm", "prob_magnet_side",
                 "active_exp_mm", "exp_inside_band")
CONVERGENCE_COLUMNS = ("diameter_mm", "n_samples", "p05_mm", "p50_mm", "p95_mm",
                       "band_width_mm", "prob_magnet_side")
MEASURE_COLUMNS = ("input", "diameter_mm", "S1", "S1_conf", "band_width_mm",
                   "band_width_if_known_mm", "band_reduction_pct")


def band(y: np.ndarray) -> tuple[float, float, float, float]:
    """(p05, p50, p95, fraction < 0) of tip deflections y (+ bevel side, − magnet side)."""
    p = np.percentile(y, BAND)
    return float(p[0]), float(p[1]), float(p[2]), float(np.mean(y < 0))


def analyse_bands(targets, results) -> list[list[Any]]:
    rows = []
    for d_mm, name, exp in targets:
        p05, p50, p95, magnet = band(_outputs_matrix(results, name))
        inside = None if exp is None else ("true" if p05 <= exp <= p95 else "false")
        rows.append([d_mm, p05, p50, p95, magnet, exp, inside])
    return rows


def convergence_counts(n: int) -> list[int]:
    """Sample counts at which the band is recomputed: 50, 100, 200, ... and n."""
    counts = [c for c in (25, 50, 100, 200, 300, 400, 500, 750, 1000, 1500, 2000) if c < n]
    return [*counts, n]


def analyse_convergence(targets, results) -> list[list[Any]]:
    """The band from the first n samples, for growing n."""
    rows = []
    for d_mm, name, _ in targets:
        y = _outputs_matrix(results, name)
        for n in convergence_counts(len(y)):
            p05, p50, p95, magnet = band(y[:n])
            rows.append([d_mm, n, p05, p50, p95, p95 - p05, magnet])
    return rows


def conditional_band_width(x: np.ndarray, y: np.ndarray, bins: int = 10) -> float:
    """Mean 5–95 % band width of y within equal-count bins of x: the band left if x were known."""
    order = np.argsort(x, kind="stable")
    widths = []
    for part in np.array_split(order, bins):
        p = np.percentile(y[part], (BAND[0], BAND[2]))
        widths.append(p[1] - p[0])
    return float(np.mean(widths))


def analyse_measure_next(study: Study, X: np.ndarray, targets, results) -> list[list[Any]]:
    """Which input, known exactly, narrows the band most: first-order indices (SALib RBD-FAST
    on the given sample: the expected fraction of variance removed by knowing the input) and
    the band width left within equal-count bins of the input."""
    from SALib.analyze import rbd_fast

    rows = []
    for d_mm, name, _ in targets:
        y = _outputs_matrix(results, name)
        if np.ptp(y) == 0:
            continue
        Si = rbd_fast.analyze(study.problem(), X, y, seed=study.settings["seed"])
        p05, _, p95, _ = band(y)
        for k, inp in enumerate(study.names):
            w = conditional_band_width(X[:, k], y)
            rows.append([inp, d_mm, float(Si["S1"][k]), float(Si["S1_conf"][k]), p95 - p05, w,
                         100 * (1 - w / (p95 - p05)) if p95 > p05 else 0.0])
    return rows


# ---------------------------------------------------------------- the run ---


def run(study: Study, out_dir: Path, cache_dir: Path, workers: int = 2,
        scheduler: str | None = None, root: Path = paths.ROOT,
        figures: bool = True) -> RunInfo:
    """Sample, evaluate (cached, on Dask or serially), analyse and write the study."""
    if workers < 0:
        raise ValueError(f"--workers = {workers}: must be >= 0 (0 = serial, in this process)")
    bounds = {i.name: (i.low, i.high) for i in study.inputs}
    context = study.model.setup(study.model_settings, root, bounds)  # may raise, one line
    targets = study.model.targets(context)
    X = sample(study)
    cache_dir.mkdir(parents=True, exist_ok=True)
    results, info = evaluate_all(study, X, context, cache_dir, workers, scheduler, root)
    write_samples(study, X, results, out_dir)
    summary: dict[str, Any] = {
        "study": str(study.path), "method": study.method, "model": study.model.name,
        "settings": study.settings, "samples": info.samples, "distinct": info.distinct,
        "inputs": [{"name": i.name, "range": [i.low, i.high], "distribution": i.distribution,
                    "mean": i.mean, "sd": i.sd, "reason": i.reason} for i in study.inputs],
    }
    if study.method == "morris":
        rows = analyse_morris(study, X, results, targets)
        write_csv(out_dir / "morris.csv", MORRIS_COLUMNS, rows)
        if figures:
            from pipeline.study_figures import morris_figure

            morris_figure(rows, targets, out_dir / "morris.png")
    else:
        rows = analyse_bands(targets, results)
        write_csv(out_dir / "active_bands.csv", BANDS_COLUMNS, rows)
        conv = analyse_convergence(targets, results)
        write_csv(out_dir / "convergence.csv", CONVERGENCE_COLUMNS, conv)
        write_csv(out_dir / "measure_next.csv", MEASURE_COLUMNS,
                  analyse_measure_next(study, X, targets, results))
        if figures:
            from pipeline.study_figures import bands_figure

            bands_figure(rows, conv, study.reference, out_dir / "active_bands.png")
    write_json(out_dir / "study.json", summary)
    # timings apart, so that study.json and the tables are the same bytes on every rerun
    write_json(out_dir / "timing.json", {
        "samples": info.samples, "distinct": info.distinct, "computed": info.computed,
        "cached": info.cached, "workers": "scheduler" if scheduler else workers,
        "wall_seconds": round(info.seconds, 1),
        "mean_eval_cpu_seconds": round(info.mean_eval_seconds, 3)})
    return info


def main(config: Path, workers: int, scheduler: str | None, out: Path | None,
         cache: Path | None) -> RunInfo:
    """The ``study`` step of the CLI."""
    study = load_study(config)
    out_dir = out or paths.RESULTS / "studies" / study.name
    cache_dir = cache or paths.ROOT / "build" / "studies" / study.name / "cache"
    info = run(study, out_dir, cache_dir, workers, scheduler)
    print(f"study {study.name}: {info.samples} samples, {info.distinct} distinct evaluations "
          f"({info.computed} computed, {info.cached} cached) in {info.seconds:.1f} s; "
          f"{info.mean_eval_seconds:.2f} CPU s per evaluation -> {out_dir}",
          file=sys.stderr)
    return info
